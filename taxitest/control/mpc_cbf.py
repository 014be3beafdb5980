"""MPC-CBF (paper eq. MPC-CBF) as a linear-time-varying MPC solved with cvxpy + Clarabel.

The unicycle dynamics and the CBF conditions are nonlinear, so each step linearises them about a
plan and solves the convex QP/SOCP

    min  Σ_{k=1..N} (x_k − x_ref,k)ᵀQ(x_k − x_ref,k) + Σ_{k=0..N−1} u_kᵀRu_k + ρ Σ s
    s.t. x_0 = x(t),  x_{k+1} = A_k x_k + B_k u_k + c_k           (RK4 step, exact Jacobians)
         g_jk·x_k + f_jk u_F,k + b_jk + s_jk ≥ 0,  s ≥ 0           (HOCBF row of barrier j at step k)
         u_min ≤ u_k ≤ u_max,  |ω_k| ≤ ω_max,  ‖v_k‖ ≤ v_max      (k ≥ 1 for the states)

Real-time SQP: the first linearisation point is the shifted previous plan (a rollout on the first
step); with sqp_iterations = n the step re-linearises about the new plan and solves again, up to n
rounds, and stops early once the plan moved by at most sqp_tolerance (the largest change of any planned
state or input, in their SI units). n = 1 is one linearisation per step; the first step always makes
at least first_iterations rounds. A converged plan is a fixed point of the linearisation: a local
solution of the nonlinear problem (taxitest.control.nonlinear_mpc_cbf solves that with IPOPT). Full
steps can cycle between two plans when CBF rows need slack (the L1 penalty is not smooth), so a round
that does not contract the change (by SQP_CONTRACTION) halves the step: the next linearisation point
lies that fraction of the way to the new plan. The applied plan is always the last QP's solution. A
round whose QP fails ends the iteration and the step keeps the last solved plan (status
"<status>:sqp_<why>").

The problem is built once; every quantity that changes per step is a cvxpy Parameter and the
formulation is DPP (Parameter @ Variable, multiply(Parameter, Variable)), so problem.solve reuses
the compiled problem and only maps new parameter values into Clarabel's data. Obstacle rows are
allocated for a fixed number of obstacles; unused rows are disabled by zero parameters.

With discrete_cbf=True each row is the discrete-time CBF h(x_{k+1}) ≥ (1 − γ) h(x_k) linearised
about the same trajectory instead of the continuous HOCBF condition.

Row scaling (numerics, not a change of the problem; taxitest.control.mpc_parts.ROW_SCALE): seen on the
JSBSim c172p with two obstacles, a row far inside its safe set next to rows of order 1 made Clarabel
declare the QP infeasible although every row has a slack.

Disturbance observer (ours, off by default as in the paper; mpc_parts.DisturbanceObserver): with
observer_gain L ∈ (0, 1] the controller estimates the unknown force d from how the measured velocity
departs from its own one-step prediction and predicts (dynamics and CBF rows) with d̂: offset-free MPC.
It absorbs a constant crosswind and, on a real aircraft, the lumped mismatch of the unicycle model.

Failure policy (never silent; mpc_parts.PlanKeeper): if Clarabel does not return an optimal (or
optimal_inaccurate) solution, the step applies the next input of the shifted previous plan, then brakes
once that plan is used up; ControlInfo.feasible is False either way.
"""

from __future__ import annotations

import time
from typing import Sequence

import cvxpy as cp
import numpy as np

from taxitest.control.barrier_set import make_barriers
from taxitest.control.clarabel_direct import DirectClarabel
from taxitest.control.mpc_parts import (
    DEFAULT_Q,
    DEFAULT_R,
    DisturbanceObserver,
    PlanKeeper,
    check_weights,
    reference_targets,
    rollout_guess,
    row_scale,
    unwrap_heading,
)
from taxitest.dynamics import ModelParams, rk4_step_jacobians
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle

_ACCEPTED = ("optimal", "optimal_inaccurate")
# Iterative refinement roughly doubles Clarabel's time on this problem without changing the solution
# measurably (checked against refinement on in the tests); the step is re-linearised anyway.
DEFAULT_SOLVER_OPTIONS = {"iterative_refinement_enable": False}
DEFAULT_SQP_TOLERANCE = 1e-3  # [SI units of each planned state and input]: the plan moved by at most this
SQP_CONTRACTION = 0.9  # a round that moves the plan by more than this times the last one halves the step


class MpcCbf:
    """MPC-CBF on the unicycle model. Call make_step(t, x) every dt [s].

    model: the controller's unicycle parameters (bounds on u, ω [rad/s], speed [m/s]);
    reference: a taxitest.reference.Reference; obstacles: taxitest.obstacles.Obstacle list (Δ each);
    Q (6 diagonal weights), R (2); w: corridor half-width [m]; alpha_ref, alpha_obs: (α0, α1) [1/s];
    reference_cbf: enforce the corridor barrier; discrete_cbf, gamma: use the discrete-time CBF with
    decay γ ∈ (0, 1]; slack_weight ρ: L1 weight of CBF slacks (exact penalty: zero slack whenever the
    rows can be met); max_obstacles: rows allocated (default len(obstacles)); sqp_iterations: most
    linearise-and-solve rounds per step (1: one linearisation, the default); sqp_tolerance: stop the
    rounds once the plan moved by at most this; first_iterations: the first step's least rounds;
    active_tol: a CBF row whose value is at most this [m²/s² continuous, m² discrete] counts as active;
    solver_options: Clarabel settings (default DEFAULT_SOLVER_OPTIONS); backend: "direct" maps the
    Parameters into Clarabel's data with cvxpy's compiled map and calls Clarabel itself
    (taxitest.control.clarabel_direct, fast), "cvxpy" calls problem.solve (the same problem, slower per
    step); input_reference: penalise u − u_ref (u_ref: the force that holds the reference against
    friction) instead of the paper's u, which removes the paper cost's steady along-track lag;
    observer_gain: L of the disturbance observer (0 = off, the paper's controller that never learns the wind);
    obstacle_slack_weight: the slack weight of the obstacle rows (None: slack_weight, as every row); above
    slack_weight it makes the corridor give way first when both conditions cannot hold (traffic: separation
    before tracking).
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
        sqp_iterations: int = 1,
        sqp_tolerance: float = DEFAULT_SQP_TOLERANCE,
        first_iterations: int = 3,
        active_tol: float = 1e-3,
        solver_options: dict | None = None,
        backend: str = "direct",
        input_reference: bool = False,
        observer_gain: float = 0.0,
        obstacle_slack_weight: float | None = None,
    ):
        q, r = check_weights(Q, R)
        if int(horizon) < 1 or not dt > 0:
            raise ValueError(f"horizon must be ≥ 1 and dt > 0, got {horizon}, {dt}")
        if discrete_cbf and not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if int(sqp_iterations) < 1 or not sqp_tolerance >= 0.0:
            raise ValueError(f"sqp_iterations must be ≥ 1 and sqp_tolerance ≥ 0, got {sqp_iterations}, {sqp_tolerance}")
        self.model = model
        self.reference = reference
        self.obstacles = list(obstacles)
        self.horizon = int(horizon)
        self.dt = float(dt)
        self.discrete_cbf = bool(discrete_cbf)
        self.gamma = float(gamma)
        self.active_tol = float(active_tol)
        self.sqp_iterations = int(sqp_iterations)
        self.sqp_tolerance = float(sqp_tolerance)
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
        self._observer = DisturbanceObserver(model, self.dt, observer_gain)
        self._plan = PlanKeeper(model, self.horizon, self.dt)
        self._rows: np.ndarray | None = None  # the accepted plan's CBF rows before scaling, (barriers, N)
        if obstacle_slack_weight is not None and not obstacle_slack_weight >= 0.0:
            raise ValueError(f"obstacle_slack_weight must be ≥ 0, got {obstacle_slack_weight}")
        self._obstacle_slack_weight = None if obstacle_slack_weight is None else float(obstacle_slack_weight)
        self._build(q, r, float(slack_weight))

    @property
    def disturbance(self) -> np.ndarray:
        """d̂ [N], the observer's estimate (stays 0 when it is off)."""
        return self._observer.estimate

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
            if self._obstacle_slack_weight is None:
                cost += (slack_weight / scale) * cp.sum(self._s)
            else:  # obstacle rows weigh more: when both cannot hold, the corridor gives way, not the separation
                weights = np.full(rows, self._obstacle_slack_weight)
                if self._reference_row is not None:
                    weights[self._reference_row] = slack_weight
                cost += cp.sum(cp.multiply(np.repeat(weights / scale, n), self._s))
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
        self._scale = np.ones((rows, n))
        self.solver_iterations = 0  # Clarabel's iterations in the last QP
        if self.backend == "direct":
            for param in self.problem.parameters():  # any value: only the map's structure is compiled
                param.value = np.zeros(param.shape)
            self._direct = DirectClarabel(self.problem, self.solver_options)

    # ----------------------------------------------------------------- one control step
    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        times = t + self.dt * np.arange(self.horizon + 1)
        ref = self.reference.sample(times)
        x = unwrap_heading(x, ref.theta[0])
        d = self._observer.update(x)
        x_ref, u_ref = reference_targets(ref, self.model, self.input_reference)
        self._set(self._qxref, (x_ref * self._q_scaled[None, :]).reshape(-1))
        self._set(self._rus, (u_ref * self._r_scaled[None, :]).reshape(-1))
        self._set(self._x0, x)
        guess = self._plan.warm_start(x, d)
        if guess is None:
            x_bar, u_bar = rollout_guess(x, ref, self.horizon, self.dt, self.model, d)
            rounds = max(self.first_iterations, self.sqp_iterations)
        else:
            x_bar, u_bar = guess
            rounds = self.sqp_iterations
        accepted = None
        status = "not_solved"
        made = 0
        step, last_change = 1.0, np.inf
        for _ in range(rounds):
            self._linearise(x_bar, u_bar, times, ref, d)
            status = self._solve()
            made += 1
            if status not in _ACCEPTED:
                break
            x_new = np.vstack([x[None, :], self._solution[self._z].reshape(self.horizon, 6)])
            u_new = self._solution[self._u].reshape(self.horizon, 2).copy()
            change = max(float(np.max(np.abs(x_new - x_bar))), float(np.max(np.abs(u_new - u_bar))))
            accepted = (x_new, u_new, self._accepted_info(status))
            if change <= self.sqp_tolerance:
                break
            if change > SQP_CONTRACTION * last_change:  # not contracting (full steps can cycle): damp
                step *= 0.5
            last_change = change
            x_bar, u_bar = x_bar + step * (x_new - x_bar), u_bar + step * (u_new - u_bar)
        if accepted is not None:
            x_plan, u_plan, info = accepted
            if status not in _ACCEPTED:  # a later round failed: keep the last solved plan, and say so
                info.status = f"{info.status}:sqp_{status}"
            self._plan.accept(x_plan, u_plan)
            u = u_plan[0].copy()
        else:
            self._rows = None
            u, info = self._plan.fallback(x, status, d)
        info.iterations = made
        info.solve_ms = 1e3 * (time.perf_counter() - start)
        self._observer.remember(x, u)
        return u, info

    def predicted(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last accepted plan (states (N+1, 6), inputs (N, 2)), e.g. for plots; None before the first."""
        return self._plan.predicted()

    def cbf_rows(self) -> np.ndarray | None:
        """The last accepted plan's CBF rows as the QP had them, before row scaling and without slack:
        (barriers, N), row k of barrier j evaluated at the plan's x_k, u_k (continuous: the linearised
        ψ̇1 + α1 ψ1 [m²/s²]; discrete: the linearised h(x_{k+1}) − (1 − γ) h(x_k) [m²]). None after a failure."""
        return None if self._rows is None else self._rows.copy()

    def _accepted_info(self, status: str) -> ControlInfo:
        """ControlInfo of a solved round; keeps its unscaled rows for cbf_rows."""
        if not self._n_rows:
            self._rows = np.zeros((0, self.horizon))
            return ControlInfo(status=status, feasible=True, slack=0.0)
        rows = self._row_values()
        slack = self._solution[self._s].reshape(self._n_rows, self.horizon)
        self._rows = (rows / self._scale)[: len(self.barriers)]
        values = rows + slack
        active = tuple(b.name for j, b in enumerate(self.barriers) if values[j].min() <= self.active_tol)
        worst = float(slack.max())
        return ControlInfo(status=status, feasible=worst <= 1e-6, slack=worst, active=active)

    def _linearise(self, x_bar: np.ndarray, u_bar: np.ndarray, times: np.ndarray, ref, d: np.ndarray) -> None:
        """Set the dynamics and CBF Parameters about (x_bar, u_bar); ref: the reference sampled at times."""
        n = self.horizon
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
        self._scale = row_scale(value)
        scale = self._scale[:, :, None]
        g0, g1, f, bb = g0 * scale, g1 * scale, f * self._scale, bb * self._scale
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
            self.solver_iterations = self._direct.iterations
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
            self.solver_iterations = self.problem.solver_stats.num_iters
            if status in _ACCEPTED:
                self._solution = {v: v.value for v in self._variables}
        if status in _ACCEPTED and not all(np.all(np.isfinite(v)) for v in self._solution.values()):
            return "solver_error"
        return status

    def _row_values(self) -> np.ndarray:
        """The CBF rows (scaled, without slack) at the current solution, (rows, N)."""
        n = self.horizon
        x_all = np.vstack([self._values[self._x0.id], self._solution[self._z].reshape(n, 6)])
        u_force = self._solution[self._u].reshape(n, 2)[:, 0]
        g0 = self._values[self._g0.id].reshape(self._n_rows, n, 6)
        values = np.sum(g0 * x_all[None, :n], axis=2) + self._values[self._b.id].reshape(self._n_rows, n)
        if self.discrete_cbf:
            values += np.sum(self._values[self._g1.id].reshape(self._n_rows, n, 6) * x_all[None, 1:], axis=2)
        else:
            values += self._values[self._f.id].reshape(self._n_rows, n) * u_force[None, :]
        return values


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
