"""MPC-CBF (paper eq. MPC-CBF) as a linear-time-varying MPC solved with cvxpy + Clarabel.

The unicycle dynamics and the CBF conditions are nonlinear, so each step linearises them about the
shifted previous solution (one real-time SQP iteration; the first step iterates a few times from a
rollout) and solves the convex QP/SOCP

    min  Σ_{k=1..N} (x_k − x_ref,k)ᵀQ(x_k − x_ref,k) + Σ_{k=0..N−1} u_kᵀRu_k + ρ Σ s
    s.t. x_0 = x(t),  x_{k+1} = A_k x_k + B_k u_k + c_k           (RK4 step, exact Jacobians)
         g_jk·x_k + f_jk u_F,k + b_jk + s_jk ≥ 0,  s ≥ 0           (HOCBF row of barrier j at step k)
         u_min ≤ u_k ≤ u_max,  |ω_k| ≤ ω_max,  ‖v_k‖ ≤ v_max      (k ≥ 1 for the states)

The problem is built once; every quantity that changes per step is a cvxpy Parameter and the
formulation is DPP (Parameter @ Variable, multiply(Parameter, Variable)), so problem.solve reuses
the compiled problem and only maps new parameter values into Clarabel's data. Obstacle rows are
allocated for a fixed number of obstacles; unused rows are disabled by zero parameters.

With discrete_cbf=True each row is the discrete-time CBF h(x_{k+1}) ≥ (1 − γ) h(x_k) linearised
about the same trajectory instead of the continuous HOCBF condition.

Row scaling (numerics, not a change of the problem): a CBF row far inside its safe set, e.g. an
obstacle 200 m away, has a value of order 10⁶ next to rows of order 1, and Clarabel then declared the
QP infeasible although every row has a slack (seen on the JSBSim c172p with two obstacles: removing
any one row made it solve). Each row whose value at the linearisation point exceeds ROW_SCALE is
divided by value / ROW_SCALE. Dividing by a positive number leaves the row's feasible set unchanged;
rows near or past their boundary (value ≤ ROW_SCALE) are untouched, so their slack and its penalty
mean what they did.

Disturbance observer (ours, off by default as in the paper): with observer_gain L ∈ (0, 1] the
controller estimates the unknown force d from how the measured velocity departs from its own
one-step prediction, d̂ ← d̂ + L m (v_meas − v_pred)/dt, and predicts (dynamics and CBF rows) with
d̂: offset-free MPC. It absorbs a constant crosswind and, on a real aircraft, the lumped
longitudinal and lateral mismatch of the unicycle model.

Failure policy (never silent): if Clarabel does not return an optimal (or optimal_inaccurate)
solution, the step applies the next input of the shifted previous plan and reports
"<status>:previous_plan"; after N consecutive failures (no plan left) it brakes: u_F = force_min,
u_τ opposing the yaw rate, reported "<status>:brake". Either way ControlInfo.feasible is False.
"""

from __future__ import annotations

import time
from typing import Sequence

import cvxpy as cp
import numpy as np

from taxitest.control.barrier_set import make_barriers
from taxitest.control.clarabel_direct import DirectClarabel
from taxitest.dynamics import ModelParams, rk4_step, rk4_step_jacobians
from taxitest.frames import unwrap_near
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle

DEFAULT_Q = (1e3, 1e3, 1e3, 1e3, 1e3, 1e3)  # paper: Q = 10³ I (the authors' code weights θ by 10⁵)
DEFAULT_R = (1e3, 1e3)  # paper: R = 10³ I
_ACCEPTED = ("optimal", "optimal_inaccurate")
# A CBF row whose value at the linearisation point exceeds this [m²/s², discrete m²] is divided by
# value / ROW_SCALE (see the module docstring: row scaling).
ROW_SCALE = 100.0
# Iterative refinement roughly doubles Clarabel's time on this problem without changing the solution
# measurably (checked against refinement on in the tests); the step is re-linearised anyway.
DEFAULT_SOLVER_OPTIONS = {"iterative_refinement_enable": False}


class MpcCbf:
    """MPC-CBF on the unicycle model. Call make_step(t, x) every dt [s].

    model: the controller's unicycle parameters (bounds on u, ω [rad/s], speed [m/s]);
    reference: a taxitest.reference.Reference; obstacles: taxitest.obstacles.Obstacle list (Δ each);
    Q (6 diagonal weights), R (2); w: corridor half-width [m]; alpha_ref, alpha_obs: (α0, α1) [1/s];
    reference_cbf: enforce the corridor barrier; discrete_cbf, gamma: use the discrete-time CBF with
    decay γ ∈ (0, 1]; slack_weight ρ: L1 weight of CBF slacks (exact penalty: zero slack whenever the
    rows can be met); max_obstacles: rows allocated (default len(obstacles)); first_iterations:
    SQP iterations of the first step; active_tol: a CBF row whose value is at most this [m²/s²
    continuous, m² discrete] counts as active; solver_options: Clarabel settings (default
    DEFAULT_SOLVER_OPTIONS); backend: "direct" maps the Parameters into Clarabel's data with
    cvxpy's compiled map and calls Clarabel itself (taxitest.control.clarabel_direct, fast),
    "cvxpy" calls problem.solve (the same problem, slower per step); input_reference: penalise
    u − u_ref (u_ref: the force that holds the reference against friction) instead of the paper's u,
    which removes the paper cost's steady along-track lag; observer_gain: L of the disturbance
    observer (0 = off, the paper's controller that never learns the wind).
    """

    def __init__(
        self,
        model: ModelParams,
        reference: Reference,
        obstacles: Sequence[Obstacle] = (),
        *,
        horizon: int = 20,
        dt: float = 0.1,
        Q: Sequence[float] = DEFAULT_Q,
        R: Sequence[float] = DEFAULT_R,
        w: float = 8.0,
        alpha_ref: tuple[float, float] = (10.0, 10.0),
        alpha_obs: tuple[float, float] = (10.0, 10.0),
        reference_cbf: bool = True,
        discrete_cbf: bool = False,
        gamma: float = 0.2,
        slack_weight: float = 1e6,
        max_obstacles: int | None = None,
        first_iterations: int = 3,
        active_tol: float = 1e-3,
        solver_options: dict | None = None,
        backend: str = "direct",
        input_reference: bool = False,
        observer_gain: float = 0.0,
    ):
        q = np.asarray(Q, dtype=float).reshape(-1)
        r = np.asarray(R, dtype=float).reshape(-1)
        if q.shape != (6,) or r.shape != (2,) or np.any(q < 0) or np.any(r <= 0):
            raise ValueError("Q must be 6 non-negative diagonal weights and R 2 positive ones")
        if int(horizon) < 1 or not dt > 0:
            raise ValueError(f"horizon must be ≥ 1 and dt > 0, got {horizon}, {dt}")
        if discrete_cbf and not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        self.model = model
        self.reference = reference
        self.obstacles = list(obstacles)
        self.horizon = int(horizon)
        self.dt = float(dt)
        self.discrete_cbf = bool(discrete_cbf)
        self.gamma = float(gamma)
        self.active_tol = float(active_tol)
        self.first_iterations = max(1, int(first_iterations))
        n_obs = len(self.obstacles) if max_obstacles is None else int(max_obstacles)
        if n_obs < len(self.obstacles):
            raise ValueError(f"max_obstacles={n_obs} is below the {len(self.obstacles)} obstacles given")
        self.barriers = make_barriers(
            reference, self.obstacles, w=w, alpha_ref=alpha_ref, alpha_obs=alpha_obs, reference_cbf=reference_cbf
        )
        self._n_rows = len(self.barriers) + (n_obs - len(self.obstacles))
        self._reference_row = 0 if reference_cbf else None  # make_barriers puts the corridor first
        if backend not in ("direct", "cvxpy"):
            raise ValueError(f"backend must be 'direct' or 'cvxpy', got {backend!r}")
        self.backend = backend
        self.input_reference = bool(input_reference)
        self.solver_options = dict(DEFAULT_SOLVER_OPTIONS if solver_options is None else solver_options)
        if not 0.0 <= observer_gain <= 1.0:
            raise ValueError(f"observer_gain must be in [0, 1], got {observer_gain}")
        self.observer_gain = float(observer_gain)
        self.disturbance = np.zeros(2)  # d̂ [N], the observer's estimate (stays 0 when it is off)
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (x, u) of the previous step
        self._build(q, r, float(slack_weight))
        self._plan_x: np.ndarray | None = None
        self._plan_u: np.ndarray | None = None
        self._plan_age = 0

    # ----------------------------------------------------------------- problem, built once
    def _build(self, q: np.ndarray, r: np.ndarray, slack_weight: float) -> None:
        """Variables x_0 (pinned to the measurement), z = [x_1..x_N] flat, u flat, slacks.

        The cost is quad_form of the flat variables (so cvxpy adds no auxiliary variables) minus a
        Parameter-weighted linear term: Σ (x − x_ref)ᵀQ(x − x_ref) up to a constant. The RK4 Jacobians
        are split into entries that never change (constants) and entries that depend on the
        linearisation point (Parameters, one column per entry over the horizon).
        """
        n, m = self.horizon, self.model
        scale = max(q.max(), r.max())  # normalise the cost; the minimiser is unchanged
        self._varying_a, self._varying_b, a_const, b_const = _jacobian_structure(self.dt, m)
        # (rows, cols) of the varying entries, to gather them from the horizon's Jacobians in one index
        self._varying_a_index = tuple(np.array(self._varying_a, dtype=int).reshape(-1, 2).T)
        self._varying_b_index = tuple(np.array(self._varying_b, dtype=int).reshape(-1, 2).T)
        self._x0 = cp.Parameter(6)
        x0 = cp.Variable(6)
        self._z = z = cp.Variable(6 * n)
        self._u = u = cp.Variable(2 * n)
        X = cp.reshape(z, (n, 6), order="C")  # x_1..x_N
        U = cp.reshape(u, (n, 2), order="C")
        prev = cp.vstack([cp.reshape(x0, (1, 6), order="C"), X[:-1]]) if n > 1 else cp.reshape(x0, (1, 6), order="C")
        self._pa = cp.Parameter((n, len(self._varying_a)))
        self._pb = cp.Parameter((n, len(self._varying_b)))
        self._c = cp.Parameter((n, 6))
        self._qxref = cp.Parameter(6 * n)
        cons = [x0 == self._x0]
        for i in range(6):
            rhs = prev @ a_const[i] + U @ b_const[i] + self._c[:, i]
            for col, (ii, j) in enumerate(self._varying_a):
                if ii == i:
                    rhs = rhs + cp.multiply(self._pa[:, col], prev[:, j])
            for col, (ii, j) in enumerate(self._varying_b):
                if ii == i:
                    rhs = rhs + cp.multiply(self._pb[:, col], U[:, j])
            cons.append(X[:, i] == rhs)
        cons += [U[:, 0] >= m.force_min, U[:, 0] <= m.force_max, U[:, 1] >= m.torque_min, U[:, 1] <= m.torque_max]
        cons += [X[:, 5] <= m.max_yaw_rate, X[:, 5] >= -m.max_yaw_rate, cp.norm(X[:, 2:4], 2, axis=1) <= m.max_speed]
        cost = cp.quad_form(z, np.diag(np.tile(q / scale, n))) - 2.0 * (self._qxref @ z)
        self._rus = cp.Parameter(2 * n)  # R u_ref (zero unless input_reference)
        cost += cp.quad_form(u, np.diag(np.tile(r / scale, n))) - 2.0 * (self._rus @ u)
        self._q_scaled = q / scale
        self._r_scaled = r / scale
        rows = self._n_rows
        if rows:
            self._s = cp.Variable(rows * n)  # no nonneg attribute: it would hide the variable from DirectClarabel
            cons.append(self._s >= 0)
            cost += (slack_weight / scale) * cp.sum(self._s)
            self._g0 = cp.Parameter((rows * n, 6))  # on x_k
            self._b = cp.Parameter(rows * n)
            self._row_expr = cp.sum(cp.multiply(self._g0, cp.vstack([prev] * rows)), axis=1) + self._b
            if self.discrete_cbf:
                self._g1 = cp.Parameter((rows * n, 6))  # on x_{k+1}
                self._row_expr += cp.sum(cp.multiply(self._g1, cp.vstack([X] * rows)), axis=1)
            else:
                self._f = cp.Parameter(rows * n)  # on u_F,k
                self._row_expr += cp.multiply(self._f, cp.hstack([U[:, 0]] * rows))
            cons.append(self._row_expr + self._s >= 0)
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():
            raise RuntimeError("MPC-CBF problem is not DPP: it would be recompiled at every step")
        self._variables = [z, u] + ([self._s] if rows else [])
        self._values: dict[int, np.ndarray] = {}
        self._solution: dict = {}
        self.iterations = 0
        if self.backend == "direct":
            for param in self.problem.parameters():  # any value: only the map's structure is compiled
                param.value = np.zeros(param.shape)
            self._direct = DirectClarabel(self.problem, self.solver_options)

    # ----------------------------------------------------------------- one control step
    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        x = np.array(x, dtype=float).reshape(6)
        times = t + self.dt * np.arange(self.horizon + 1)
        ref = self.reference.sample(times)
        x[4] = unwrap_near(x[4], ref.theta[0])  # the measured θ unwrapped near θ_ref
        self._observe(x)
        self._set_reference(ref)
        self._set(self._x0, x)
        if self._plan_u is None:
            x_bar, u_bar = self._rollout_guess(x, ref)
            iterations = self.first_iterations
        else:
            x_bar, u_bar = self._shifted_plan(x)
            iterations = 1
        status = "not_solved"
        for _ in range(iterations):
            self._linearise(x_bar, u_bar, times, ref)
            status = self._solve()
            if status not in _ACCEPTED:
                break
            x_bar = np.vstack([x[None, :], self._solution[self._z].reshape(self.horizon, 6)])
            u_bar = self._solution[self._u].reshape(self.horizon, 2).copy()
        if status in _ACCEPTED:
            self._plan_x, self._plan_u, self._plan_age = x_bar, u_bar, 0
            u = u_bar[0].copy()
            slack = float(self._solution[self._s].max()) if self._n_rows else 0.0
            info = ControlInfo(status=status, feasible=slack <= 1e-6, slack=slack, active=self._active_names())
        else:
            u, info = self._fallback(x, status)
        info.solve_ms = 1e3 * (time.perf_counter() - start)
        self._last = (x, u.copy())
        return u, info

    def _observe(self, x: np.ndarray) -> None:
        """Update d̂ from the velocity the model predicted for this step and the one measured."""
        if self.observer_gain == 0.0 or self._last is None:
            return
        x_prev, u_prev = self._last
        x_prev = x_prev.copy()
        x_prev[4] = unwrap_near(x_prev[4], x[4])  # same branch of θ as the measurement
        predicted = rk4_step(x_prev, u_prev, self.dt, self.model, self.disturbance)
        self.disturbance = self.disturbance + self.observer_gain * self.model.mass * (x[2:4] - predicted[2:4]) / self.dt

    def predicted(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last accepted plan (states (N+1, 6), inputs (N, 2)), e.g. for plots; None before the first."""
        if self._plan_x is None:
            return None
        return self._plan_x.copy(), self._plan_u.copy()

    def _set_reference(self, ref) -> None:
        omega = np.asarray(ref.curvature) * np.asarray(ref.speed)
        x_ref = np.column_stack([ref.p[1:], ref.velocity[1:], ref.theta[1:], omega[1:]])
        self._set(self._qxref, (x_ref * self._q_scaled[None, :]).reshape(-1))
        u_ref = np.zeros((self.horizon, 2))
        if self.input_reference:  # the force that keeps the model on the reference: m (a_ref + (f0/m) v_ref)·T
            m = self.model
            tangent = np.column_stack([np.cos(ref.theta[:-1]), np.sin(ref.theta[:-1])])
            drive = m.mass * np.asarray(ref.acceleration[:-1]) + m.friction * np.asarray(ref.velocity[:-1])
            u_ref[:, 0] = np.clip(np.sum(drive * tangent, axis=1), m.force_min, m.force_max)
        self._set(self._rus, (u_ref * self._r_scaled[None, :]).reshape(-1))

    def _rollout_guess(self, x: np.ndarray, ref) -> tuple[np.ndarray, np.ndarray]:
        """First step: hold the force that balances friction at the reference speed, no torque."""
        m = self.model
        force = np.clip(m.friction * float(np.max(ref.speed)), m.force_min, m.force_max)
        u_bar = np.tile([force, 0.0], (self.horizon, 1))
        x_bar = [x]
        for k in range(self.horizon):
            x_bar.append(rk4_step(x_bar[-1], u_bar[k], self.dt, m, self.disturbance))
        return np.array(x_bar), u_bar

    def _shifted_plan(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        px, pu = self._plan_x, self._plan_u
        u_bar = np.vstack([pu[1:], pu[-1:]])
        tail = rk4_step(px[-1], pu[-1], self.dt, self.model, self.disturbance)
        x_bar = np.vstack([x[None, :], px[2:], tail[None, :]])
        return x_bar, u_bar

    def _linearise(self, x_bar: np.ndarray, u_bar: np.ndarray, times: np.ndarray, ref) -> None:
        """Set the dynamics and CBF Parameters about (x_bar, u_bar); ref: the reference sampled at times."""
        n = self.horizon
        d = self.disturbance
        f_bar, a, b = rk4_step_jacobians(x_bar[:n], u_bar, self.dt, self.model, d)
        self._set(self._pa, a[:, self._varying_a_index[0], self._varying_a_index[1]])
        self._set(self._pb, b[:, self._varying_b_index[0], self._varying_b_index[1]])
        self._set(self._c, f_bar - (a @ x_bar[:n, :, None])[:, :, 0] - (b @ u_bar[:, :, None])[:, :, 0])
        if not self._n_rows:
            return
        g0 = np.zeros((self._n_rows, n, 6))
        g1 = np.zeros((self._n_rows, n, 6))
        f = np.zeros((self._n_rows, n))
        bb = np.zeros((self._n_rows, n))  # unused obstacle rows stay 0 + s ≥ 0
        decay = 1.0 - self.gamma
        for j, barrier in enumerate(self.barriers):
            if self.discrete_cbf:
                h, grad = barrier.h_gradient(x_bar, times)
                lin = h - np.sum(grad * x_bar, axis=1)  # h(x) ≈ lin + grad·x
                g1[j], g0[j] = grad[1:], -decay * grad[:n]
                bb[j] = lin[1:] - decay * lin[:n]
            else:
                center = (ref.p[:n], ref.velocity[:n], ref.acceleration[:n]) if j == self._reference_row else None
                value, grad, grad_u = barrier.condition_gradients(x_bar[:n], u_bar, times[:n], self.model, d, center)
                g0[j], f[j] = grad, grad_u[:, 0]
                bb[j] = value - np.sum(grad * x_bar[:n], axis=1) - grad_u[:, 0] * u_bar[:, 0]
        value = np.sum(g0 * x_bar[None, :n], axis=2) + bb + f * u_bar[None, :, 0]
        if self.discrete_cbf:
            value += np.sum(g1 * x_bar[None, 1:], axis=2)
        scale = 1.0 / np.maximum(1.0, value / ROW_SCALE)[:, :, None]  # rows far inside their safe set
        g0, g1, f, bb = g0 * scale, g1 * scale, f * scale[:, :, 0], bb * scale[:, :, 0]
        self._set(self._g0, g0.reshape(-1, 6))
        self._set(self._b, bb.reshape(-1))
        if self.discrete_cbf:
            self._set(self._g1, g1.reshape(-1, 6))
        else:
            self._set(self._f, f.reshape(-1))

    def _set(self, param: cp.Parameter, value: np.ndarray) -> None:
        self._values[param.id] = value

    def _solve(self) -> str:
        """Solve for the current parameter values; afterwards self._solution holds z, u and s."""
        if self.backend == "direct":
            status = self._direct.solve(self._values)
            self.iterations = self._direct.iterations
            if status in _ACCEPTED:
                self._solution = {v: self._direct.value(v) for v in self._variables}
        else:
            for param in self.problem.parameters():
                param.value = self._values[param.id]
            try:
                self.problem.solve(solver=cp.CLARABEL, **self.solver_options)
            except cp.error.SolverError:
                return "solver_error"
            status = str(self.problem.status)
            self.iterations = self.problem.solver_stats.num_iters
            if status in _ACCEPTED:
                self._solution = {v: v.value for v in self._variables}
        if status in _ACCEPTED and not all(np.all(np.isfinite(v)) for v in self._solution.values()):
            return "solver_error"
        return status

    def _active_names(self) -> tuple[str, ...]:
        """Barriers with a row (at any predicted step) at or below active_tol, slack included."""
        if not self._n_rows:
            return ()
        n = self.horizon
        x_all = np.vstack([self._values[self._x0.id], self._solution[self._z].reshape(n, 6)])
        u_force = self._solution[self._u].reshape(n, 2)[:, 0]
        g0 = self._values[self._g0.id].reshape(self._n_rows, n, 6)
        values = np.sum(g0 * x_all[None, :n], axis=2) + self._values[self._b.id].reshape(self._n_rows, n)
        if self.discrete_cbf:
            values += np.sum(self._values[self._g1.id].reshape(self._n_rows, n, 6) * x_all[None, 1:], axis=2)
        else:
            values += self._values[self._f.id].reshape(self._n_rows, n) * u_force[None, :]
        values += self._solution[self._s].reshape(self._n_rows, n)
        return tuple(b.name for j, b in enumerate(self.barriers) if values[j].min() <= self.active_tol)

    def _fallback(self, x: np.ndarray, status: str) -> tuple[np.ndarray, ControlInfo]:
        m = self.model
        if self._plan_u is not None and self._plan_age + 1 < self.horizon:
            self._plan_age += 1
            self._plan_x, self._plan_u = self._shifted_plan(x)
            u = self._plan_u[0].copy()
            outcome = "previous_plan"
        else:
            self._plan_x = self._plan_u = None
            torque = np.clip(-m.yaw_inertia * x[5] / self.dt, m.torque_min, m.torque_max)
            u = np.array([m.force_min, torque])
            outcome = "brake"
        return u, ControlInfo(status=f"{status}:{outcome}", feasible=False, slack=float("nan"))


def _jacobian_structure(dt: float, model: ModelParams):
    """Which entries of the RK4 Jacobians A, B depend on the linearisation point, and the constant rest.

    Found numerically from random points (the structure follows from the model: the heading and
    the force couple into position and velocity); returns (varying A entries [(i, j)], varying B
    entries, A with varying entries zeroed, B likewise).
    """
    rng = np.random.default_rng(0)
    x = rng.normal(size=(8, 6)) * [10, 10, 3, 3, 3, 1]
    u = rng.normal(size=(8, 2)) * [2, 5]
    _, a, b = rk4_step_jacobians(x, u, dt, model)
    vary_a = np.ptp(a, axis=0) > 1e-12
    vary_b = np.ptp(b, axis=0) > 1e-12
    a_const = np.where(vary_a, 0.0, a[0])
    b_const = np.where(vary_b, 0.0, b[0])
    return [tuple(ij) for ij in np.argwhere(vary_a)], [tuple(ij) for ij in np.argwhere(vary_b)], a_const, b_const
