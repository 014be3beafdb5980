"""Barrier functions: every derivative against finite differences along simulated trajectories."""

import functools

import numpy as np
import pytest

from taxitest.barriers import obstacle_barrier, reference_barrier
from taxitest.dynamics import ModelParams, rk4_step, state_from_pose
from taxitest.obstacles import Obstacle
from taxitest.reference import build_reference

PARAMS = ModelParams(mass=1.5, yaw_inertia=1.0, friction=0.3)
WIND = np.array([0.4, -1.5])


def _curved_reference():
    return build_reference(np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0]]), turn_radius=10.0, speed=3.0)


def _barriers():
    static = obstacle_barrier(Obstacle("static", (20.0, 5.0), safe_distance=10.0), 2.0, 3.0)
    moving = obstacle_barrier(Obstacle("moving", (30.0, -10.0), velocity=(-1.0, 0.8), safe_distance=6.0), 1.0, 4.0)
    ref = reference_barrier(_curved_reference(), width=8.0, alpha0=0.5, alpha1=2.0)
    return [static, moving, ref]


@functools.lru_cache(maxsize=None)
def _simulate(dt=1e-3, total=16.0):
    """A turning, accelerating trajectory under wind; u is constant so the trajectory is smooth."""
    x = state_from_pose(0.0, 1.0, 0.1, 2.5)
    x[5] = -0.3
    u = np.array([1.2, 0.05])
    ts, xs, us = [], [], []
    for i in range(int(total / dt)):
        t = i * dt
        ts.append(t)
        xs.append(x)
        us.append(u)
        x = rk4_step(x, u, dt, PARAMS, WIND)
    return np.array(ts), np.array(xs), np.array(us)


@pytest.mark.parametrize("index", range(3))
def test_time_derivatives_match_finite_differences_along_a_trajectory(index):
    barrier = _barriers()[index]
    ts, xs, us = _simulate()
    dt = ts[1] - ts[0]
    h = barrier.h(xs, ts)
    h_dot = barrier.h_dot(xs, ts)
    h_ddot = barrier.h_ddot(xs, us, ts, PARAMS, WIND)
    fd_h = (h[2:] - h[:-2]) / (2 * dt)
    fd_h_dot = (h_dot[2:] - h_dot[:-2]) / (2 * dt)
    scale_1 = np.max(np.abs(h_dot)) + 1.0
    scale_2 = np.max(np.abs(h_ddot)) + 1.0
    # the reference's acceleration jumps where a line meets an arc: ḧ_r jumps there, skip those samples
    _, _, c_ddot = barrier.center(ts)
    smooth = np.linalg.norm(c_ddot[2:] - c_ddot[:-2], axis=1) < 0.05
    assert smooth.mean() > 0.99
    np.testing.assert_allclose(fd_h[smooth], h_dot[1:-1][smooth], atol=1e-6 * scale_1)
    np.testing.assert_allclose(fd_h_dot[smooth], h_ddot[1:-1][smooth], atol=1e-6 * scale_2)


def test_wrong_sign_of_the_paper_would_fail():
    """The paper's ḣ_o = (p_o − p)ᵀv is the negative of dh_o/dt: check ours is the right one."""
    barrier = _barriers()[0]
    x = np.array([10.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # west of the obstacle at (20, 5), driving east
    assert barrier.h_dot(x, 0.0) < 0.0  # approaching: h decreases


@pytest.mark.parametrize("index", range(3))
def test_condition_is_the_hocbf_expression_and_affine_in_force_only(index):
    barrier = _barriers()[index]
    ts, xs, us = _simulate(dt=0.05, total=10.0)
    a, b = barrier.condition(xs, ts, PARAMS, WIND)
    assert np.all(a[:, 1] == 0.0)
    lhs = np.sum(a * us, axis=1) + b
    expected = (
        barrier.h_ddot(xs, us, ts, PARAMS, WIND)
        + (barrier.alpha0 + barrier.alpha1) * barrier.h_dot(xs, ts)
        + barrier.alpha0 * barrier.alpha1 * barrier.h(xs, ts)
    )
    np.testing.assert_allclose(lhs, expected, rtol=1e-10, atol=1e-9)
    psi1 = barrier.psi1(xs, ts)
    np.testing.assert_allclose(psi1, barrier.h_dot(xs, ts) + barrier.alpha0 * barrier.h(xs, ts))


@pytest.mark.parametrize("index", range(3))
def test_gradients_match_finite_differences(index):
    barrier = _barriers()[index]
    rng = np.random.default_rng(index)
    eps = 1e-6
    for _ in range(5):
        t = rng.uniform(0.0, 20.0)
        x = rng.normal(size=6) * [15, 15, 2, 2, 2, 0.5] + [20, 10, 0, 0, 0, 0]
        u = rng.normal(size=2) * [2, 3]
        value, grad_x, grad_u = barrier.condition_gradients(x, u, t, PARAMS, WIND)
        np.testing.assert_allclose(value, barrier.condition_value(x, u, t, PARAMS, WIND))
        for i in range(6):
            dx = np.zeros(6)
            dx[i] = eps
            fd = (barrier.condition_value(x + dx, u, t, PARAMS, WIND)
                  - barrier.condition_value(x - dx, u, t, PARAMS, WIND)) / (2 * eps)
            np.testing.assert_allclose(grad_x[i], fd, atol=1e-5 * (1 + abs(fd)))
        for i in range(2):
            du = np.zeros(2)
            du[i] = eps
            fd = (barrier.condition_value(x, u + du, t, PARAMS, WIND)
                  - barrier.condition_value(x, u - du, t, PARAMS, WIND)) / (2 * eps)
            np.testing.assert_allclose(grad_u[i], fd, atol=1e-5 * (1 + abs(fd)))
        h, grad_h = barrier.h_gradient(x, t)
        np.testing.assert_allclose(h, barrier.h(x, t))
        for i in range(6):
            dx = np.zeros(6)
            dx[i] = eps
            fd = (barrier.h(x + dx, t) - barrier.h(x - dx, t)) / (2 * eps)
            np.testing.assert_allclose(grad_h[i], fd, atol=1e-5 * (1 + abs(fd)))


def test_known_values():
    ref = reference_barrier(build_reference(np.array([[0.0, 0.0], [100.0, 0.0]]), 1.0, 2.0), width=8.0)
    x = np.array([0.0, 3.0, 2.0, 0.0, 0.0, 0.0])  # 3 m left of the reference at t = 0, same velocity
    assert ref.h(x, 0.0) == pytest.approx(0.5 * (64 - 9))
    assert ref.h_dot(x, 0.0) == pytest.approx(0.0)
    obs = obstacle_barrier(Obstacle("o", (0.0, 0.0), safe_distance=10.0))
    assert obs.h(x, 0.0) == pytest.approx(0.5 * (9 - 100))


class _Circling(Obstacle):
    """An obstacle that does not move on a straight line (like traffic's predicted aircraft)."""

    def position(self, t):
        t = np.asarray(t, dtype=float)
        return np.stack([self.p0[0] + 5.0 * np.cos(t), self.p0[1] + 5.0 * np.sin(t)], axis=-1)


def test_the_stacked_centres_are_each_barriers_own_for_straight_and_other_motion():
    from taxitest.barriers import BarrierStack

    ref = build_reference(np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 40.0]]), turn_radius=5.0, speed=3.0)
    barriers = [reference_barrier(ref), obstacle_barrier(Obstacle("o", (20.0, 6.0), velocity=(1.0, -0.5))),
                obstacle_barrier(_Circling("c", (30.0, -6.0))), obstacle_barrier(Obstacle("s", (40.0, 8.0)))]
    t = np.linspace(0.0, 3.0, 7)
    stacked = BarrierStack(barriers).centers(t)
    for j, b in enumerate(barriers):
        for got, want in zip(stacked, b.center(t)):
            np.testing.assert_array_equal(got[j], np.broadcast_to(want, got[j].shape))


def test_the_stacked_rows_are_each_barriers_own_bit_for_bit_with_or_without_the_heading():
    from taxitest.barriers import BarrierStack

    barriers = _barriers()
    stack = BarrierStack(barriers)
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 9)
    x = rng.normal(size=(9, 6)) * [15, 15, 2, 2, 2, 0.5] + [20, 10, 0, 0, 0, 0]
    u = rng.normal(size=(9, 2)) * [2, 3]
    heading = np.stack([np.cos(x[:, 4]), np.sin(x[:, 4])], axis=-1)
    centers = stack.centers(t)
    given = stack.condition_gradients(x, u, centers, PARAMS, WIND, heading)
    for got, want in zip(stack.condition_gradients(x, u, centers, PARAMS, WIND), given):
        assert got.tobytes() == want.tobytes()
    for j, barrier in enumerate(barriers):
        for got, want in zip(given, barrier.condition_gradients(x, u, t, PARAMS, WIND)):
            assert got[j].tobytes() == want.tobytes()
