"""Known answer: with no CBF rows and every bound far away, the LTV-MPC is a finite-horizon LQ problem,
so its first input is the one the discrete Riccati recursion gives on the same A_k, B_k, Q, R and N.

The MPC's cost is Σ_{k=1..N} (x_k − x_ref,k)ᵀQ(x_k − x_ref,k) + Σ_{k=0..N−1} (u_k − u_ref)ᵀR(u_k − u_ref)
(u_ref = 0 with the paper's cost, input_reference=False), so the recursion starts from P_N = Q and
adds Q at k = 1..N−1 only.
"""

import math

import numpy as np
import pytest

from taxitest.control.mpc_cbf import MpcCbf
from taxitest.dynamics import ModelParams, rk4_step, rk4_step_jacobians
from taxitest.reference import Reference

FAR = 1e9  # bounds that never bind
MODEL = ModelParams(mass=1.0, yaw_inertia=1.0, friction=0.3, force_min=-FAR, force_max=FAR, torque_min=-FAR,
                    torque_max=FAR, max_yaw_rate=FAR, max_speed=FAR)
N, DT = 20, 0.1
Q = np.array([1e3, 2e3, 1e2, 3e2, 1e4, 1e3])  # unequal weights, so a permuted index would show
R = np.array([1e3, 5e2])
HEADING = 0.7  # [rad] of the straight line
SPEED = 3.0  # [m/s]
DIRECTION = np.array([math.cos(HEADING), math.sin(HEADING)])
LINE = Reference.straight((0.0, 0.0), tuple(1000.0 * DIRECTION), SPEED)
U_REF = np.array([MODEL.friction * SPEED, 0.0])  # the force that holds the line against friction [N]
X_REF0 = np.array([0.0, 0.0, *(SPEED * DIRECTION), HEADING, 0.0])  # the reference state at t = 0


def riccati_first_gain(a, b, q, r, n):
    """K_0 of the finite-horizon LQR: u_0 = −K_0 x_0 for min Σ_{k=1..n} x_kᵀq x_k + Σ_{k=0..n−1} u_kᵀr u_k."""
    p = q.copy()
    for _ in range(n - 1):
        p = q + a.T @ p @ a - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def affine_lq_first_input(x0, a, b, c, x_ref, u_ref, q, r):
    """u_0 of min Σ_{k=1..n} (x_k − x_ref,k)ᵀq(·) + Σ_{k=0..n−1} (u_k − u_ref)ᵀr(·) s.t. x_{k+1} = a_k x_k + b_k u_k
    + c_k: the Riccati recursion with affine terms, V_k(x) = xᵀP_k x − 2 p_kᵀx + const, u_k = −K_k x + f_k."""
    p_mat, p_vec = q.copy(), q @ x_ref[-1]
    for k in range(len(a) - 1, -1, -1):
        s = r + b[k].T @ p_mat @ b[k]
        gain = np.linalg.solve(s, b[k].T @ p_mat @ a[k])
        feed = np.linalg.solve(s, r @ u_ref + b[k].T @ (p_vec - p_mat @ c[k]))
        closed, drift = a[k] - b[k] @ gain, b[k] @ feed + c[k]
        p_vec = q @ x_ref[k] + gain.T @ r @ (feed - u_ref) + closed.T @ (p_vec - p_mat @ drift)
        p_mat = q + gain.T @ r @ gain + closed.T @ p_mat @ closed
    return feed - gain @ x0


def make_mpc(backend: str, input_reference: bool = True) -> MpcCbf:
    return MpcCbf(MODEL, LINE, horizon=N, dt=DT, q_diag=Q, r_diag=R, reference_cbf=False, first_iterations=1,
                  input_reference=input_reference, backend=backend)


@pytest.mark.parametrize("backend", ["direct", "cvxpy"])
def test_first_input_is_the_finite_horizon_lqr_gain_on_a_straight_line(backend):
    # Errors in position and velocity keep θ = θ_ref and ω = 0 along the MPC's rollout, so every step is
    # linearised at the same point: A, B are constant and the line itself is a trajectory of the model.
    _, a, b = rk4_step_jacobians(X_REF0, U_REF, DT, MODEL)
    gain = riccati_first_gain(a, b, np.diag(Q), np.diag(R), N)
    errors = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [-2.0, 0.5, 0.3, -0.2, 0.0, 0.0], [3.0, -1.0, -0.5, 0.4, 0.0, 0.0],
              [0.0, 0.0, 1.5, 0.0, 0.0, 0.0], [0.2, -4.0, 0.0, 1.0, 0.0, 0.0]]
    for error in np.array(errors):
        u, info = make_mpc(backend).make_step(0.0, X_REF0 + error)
        assert info.status == "optimal" and info.feasible
        np.testing.assert_allclose(u, U_REF - gain @ error, rtol=1e-7, atol=1e-9)
    # the comparison tells horizons apart: one step less changes the lateral-error answer by far more
    shorter = riccati_first_gain(a, b, np.diag(Q), np.diag(R), N - 1)
    assert np.max(np.abs((gain - shorter) @ np.array(errors[0]))) > 1e-3


@pytest.mark.parametrize("input_reference", [True, False])
def test_heading_and_yaw_rate_errors_match_the_time_varying_riccati_recursion(input_reference):
    # A heading or yaw-rate error makes the rollout turn, so A_k, B_k vary along the horizon; the MPC is
    # then the LQ problem on the model linearised along that rollout (paper cost: u_ref = 0 in the cost).
    u_cost = U_REF if input_reference else np.zeros(2)
    times = DT * np.arange(N + 1)
    ref = LINE.sample(times)
    x_ref = np.column_stack([ref.p, ref.velocity, ref.theta, np.zeros(N + 1)])
    for error in np.array([[0.0, 0.0, 0.0, 0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, -0.2],
                           [1.0, -0.5, 0.2, 0.1, -0.15, 0.05]]):
        x0 = X_REF0 + error
        rollout = [x0]
        for _ in range(N):
            rollout.append(rk4_step(rollout[-1], U_REF, DT, MODEL))
        x_bar = np.array(rollout[:-1])
        u_bar = np.tile(U_REF, (N, 1))
        f_bar, a, b = rk4_step_jacobians(x_bar, u_bar, DT, MODEL)
        c = f_bar - np.einsum("kij,kj->ki", a, x_bar) - np.einsum("kij,kj->ki", b, u_bar)
        expected = affine_lq_first_input(x0, a, b, c, x_ref, u_cost, np.diag(Q), np.diag(R))
        u, info = make_mpc("direct", input_reference).make_step(0.0, x0)
        assert info.status == "optimal"
        np.testing.assert_allclose(u, expected, rtol=1e-7, atol=1e-9)
