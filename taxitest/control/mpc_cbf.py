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

The problem is written once in cvxpy (taxitest.control.mpc_problem); every quantity that changes per
step is a cvxpy Parameter and the formulation is DPP (Parameter @ Variable, multiply(Parameter,
Variable)), so it compiles to one affine map from the parameter vector to Clarabel's data
(taxitest.control.conic_map). That map is kept on disk, keyed by everything that shapes it, so a run
whose problem was compiled before needs no cvxpy at all; each step writes the parameter vector in place
and Clarabel gets the changed data (taxitest.control.clarabel_direct). Obstacle rows are allocated for a
fixed number of obstacles; unused rows are disabled by zero parameters.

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
from itertools import compress
from pathlib import Path
from typing import Sequence

import numpy as np

from taxitest.barriers import BarrierStack
from taxitest.control import conic_map, mpc_problem
from taxitest.control.mpc_options import MpcCbfOptions
from taxitest.control.mpc_parts import (
    SLACK_TOL,
    physical_slack,
    reference_targets,
    rollout_guess,
    row_scale,
    set_up_shared,
    unwrap_heading,
)
from taxitest.control.options import ControllerCommon
from taxitest.dynamics import ModelParams, Rk4Jacobians, rk4_step_jacobians
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle

_ACCEPTED = ("optimal", "optimal_inaccurate")
# Iterative refinement roughly doubles Clarabel's time on this problem without changing the solution
# measurably (checked against refinement on in the tests); the step is re-linearised anyway.
DEFAULT_SOLVER_OPTIONS = {"iterative_refinement_enable": False}
SQP_CONTRACTION = 0.9  # a round that moves the plan by more than this times the last one halves the step
# the files whose text shapes the compiled map (part of the map cache's key)
MAP_SOURCES = (Path(mpc_problem.__file__), Path(conic_map.__file__))


class MpcCbf:
    """MPC-CBF on the unicycle model. Call make_step(t, x) every dt [s].

    model: the controller's unicycle parameters (bounds on u, ω [rad/s], speed [m/s]);
    reference: a taxitest.reference.Reference; obstacles: taxitest.obstacles.Obstacle list (Δ each);
    w: corridor half-width [m]; options: taxitest.control.mpc_options.MpcCbfOptions (the scenario's
    [controller] keys: horizon, q_diag, r_diag, alpha_ref, alpha_obs (α0, α1) [1/s], reference_cbf,
    discrete_cbf and gamma, slack_weight ρ (exact L1 penalty: zero slack whenever the rows can be met),
    observer_gain, input_reference (penalise u − u_ref, u_ref the force that holds the reference against
    friction, instead of the paper's u), sqp_iterations and sqp_tolerance, obstacle_slack_weight: the slack weight
    of the obstacle rows (None: slack_weight; above it the corridor gives way first when both conditions cannot
    hold: traffic, separation before tracking)); keyword changes replace single options (MpcCbf(model, ref,
    horizon=10)). Not options of a scenario: max_obstacles: rows allocated (default len(obstacles));
    first_iterations: the first step's least rounds; active_tol: a CBF row whose value is at most this
    [m²/s² continuous, m² discrete] counts as active; solver_options: Clarabel settings (default
    DEFAULT_SOLVER_OPTIONS); backend: "direct" maps the Parameters into Clarabel's data with cvxpy's
    compiled map and calls Clarabel itself (taxitest.control.clarabel_direct, fast; the map from the cache
    when it is there, map_cache_dir: another folder for it), "cvxpy" calls problem.solve (the same problem,
    slower per step).
    """

    def __init__(
        self,
        model: ModelParams,
        reference: Reference,
        obstacles: Sequence[Obstacle] = (),
        *,
        dt: float = 1.0 / ControllerCommon.rate_hz,
        w: float = ControllerCommon.w,
        options: MpcCbfOptions | None = None,
        max_obstacles: int | None = None,
        first_iterations: int = 3,
        active_tol: float = 1e-3,
        solver_options: dict | None = None,
        backend: str = "direct",
        map_cache_dir: Path | None = None,
        **changes,
    ):
        q, r = set_up_shared(self, model, reference, obstacles, dt, w, options, changes, max_obstacles, active_tol)
        o = self.options
        self.sqp_iterations = int(o.sqp_iterations)
        self.sqp_tolerance = float(o.sqp_tolerance)
        self.first_iterations = max(1, int(first_iterations))
        self._stack = BarrierStack(self.barriers)
        if backend not in ("direct", "cvxpy"):
            raise ValueError(f"backend must be 'direct' or 'cvxpy', got {backend!r}")
        self.backend = backend
        self.solver_options = dict(DEFAULT_SOLVER_OPTIONS if solver_options is None else solver_options)
        self._jacobians = Rk4Jacobians(self.dt, model)
        self._offsets = self.dt * np.arange(self.horizon + 1)  # t_k − t [s]
        self._build(q, r, float(o.slack_weight), map_cache_dir)

    @property
    def disturbance(self) -> np.ndarray:
        """d̂ [N], the observer's estimate (stays 0 when it is off)."""
        return self._observer.estimate

    # ----------------------------------------------------------------- problem, built once
    def _build(self, q: np.ndarray, r: np.ndarray, slack_weight: float, map_cache_dir) -> None:
        """The problem's shape (taxitest.control.mpc_problem), its compiled map (from the cache or cvxpy) and
        the arrays each step writes: views into the map's parameter vector, or the cvxpy Parameters' values."""
        n, m = self.horizon, self.model
        # the rows' gradients are free of these state entries (the continuous condition of ω, h of all but the
        # position): the direct backend holds them at zero (_held) and _linearise checks that they stay so
        self._held_from = 2 if self.discrete_cbf else 5
        scale = max(q.max(), r.max())  # normalise the cost; the minimiser is unchanged
        varying_a, varying_b, a_const, b_const = _jacobian_structure(self.dt, m)
        # (rows, cols) of the varying entries, to gather them from the horizon's Jacobians in one index
        self._varying_a_index = tuple(np.array(varying_a, dtype=int).reshape(-1, 2).T)
        self._varying_b_index = tuple(np.array(varying_b, dtype=int).reshape(-1, 2).T)
        self._q_scaled = q / scale
        self._r_scaled = r / scale
        row_slack = None
        if self._obstacle_slack_weight is not None and self._n_rows:
            weights = np.full(self._n_rows, self._obstacle_slack_weight)
            if self._reference_row is not None:
                weights[self._reference_row] = slack_weight
            row_slack = tuple((weights / scale).tolist())
        self.shape = mpc_problem.ProblemShape(
            horizon=n, force_min=float(m.force_min), force_max=float(m.force_max), torque_min=float(m.torque_min),
            torque_max=float(m.torque_max), max_yaw_rate=float(m.max_yaw_rate), max_speed=float(m.max_speed),
            q=tuple(self._q_scaled.tolist()), r=tuple(self._r_scaled.tolist()), slack=float(slack_weight / scale),
            row_slack=row_slack,
            varying_a=tuple(tuple(int(v) for v in ij) for ij in varying_a),
            varying_b=tuple(tuple(int(v) for v in ij) for ij in varying_b),
            a_const=tuple(tuple(row) for row in a_const.tolist()),
            b_const=tuple(tuple(row) for row in b_const.tolist()),
            rows=self._n_rows, discrete_cbf=self.discrete_cbf,
        )
        self._problem = None  # the cvxpy problem, made when needed (backend "cvxpy", a cache miss, .problem)
        self.solver_iterations = 0  # Clarabel's iterations in the last QP
        self._solution: dict = {}
        # each row's factor (row_scale), written in place; spare obstacle rows keep 1 (and zero parameters)
        self._scale = np.ones((self._n_rows, n))
        if self.backend == "direct":
            conic, self.map_source = conic_map.load_or_build(
                self.shape.key_material(), MAP_SOURCES, self._compile, map_cache_dir)
            from taxitest.control.clarabel_direct import ClarabelQP

            self._qp = ClarabelQP(conic, self.solver_options)
            self._qp.hold(self._held())
            self._p = {name: self._qp.view(name) for name in conic.params}
            names = ("z", "u", "s") if self._n_rows else ("z", "u")
            self._slices = {v: slice(c, c + k) for v, (c, k) in ((v, conic.variables[v]) for v in names)}
            checked = np.concatenate([np.arange(sl.start, sl.stop) for sl in self._slices.values()])
            contiguous = np.array_equal(checked, np.arange(checked.min(), checked.max() + 1))
            self._checked = slice(int(checked.min()), int(checked.max()) + 1) if contiguous else checked
        else:
            problem, params, _ = self._cvxpy_problem()
            self.map_source = "cvxpy"
            self._p = {name: np.zeros(param.shape) for name, param in params.items()}
        self._x0_p = self._p["x0"]
        self._qxref_p = self._p["qxref"].reshape(n, 6)
        self._rus_p = self._p["rus"].reshape(n, 2)
        self._pa_p, self._pb_p, self._c_p = self._p["pa"], self._p["pb"], self._p["c"]
        self._names = tuple(b.name for b in self.barriers)
        if self._n_rows:  # the rows' parameters as (rows, N, ·) views
            self._g0_p = self._p["g0"].T.reshape(6, self._n_rows, n).transpose(1, 2, 0)
            self._b_p = self._p["b"].reshape(self._n_rows, n)
            # _g0_p's (_g1_p's) values in C order, written with them: _row_values reads these instead of copying
            # the strided view into C order on every call (the same products and sums, so the same floats)
            self._g0_c = np.zeros(self._g0_p.shape)
            if self.discrete_cbf:
                self._g1_p = self._p["g1"].T.reshape(6, self._n_rows, n).transpose(1, 2, 0)
                self._g1_c = np.zeros(self._g1_p.shape)
            else:
                self._f_p = self._p["f"].reshape(self._n_rows, n)

    def _held(self) -> dict[str, np.ndarray]:
        """The parameter values no step changes (ClarabelQP.hold): R u_ref without input_reference, the spare
        obstacle rows, and the state entries a row's gradient never has (the continuous condition is free of ω,
        h depends on the position only)."""
        n, rows = self.horizon, self._n_rows
        held = {} if self.input_reference else {"rus": np.ones(2 * n, dtype=bool)}
        if rows:
            spare = np.arange(rows) >= len(self.barriers)
            columns = np.zeros(6, dtype=bool)
            columns[self._held_from:] = True  # _linearise checks every step that the rows keep them at zero
            row_mask = np.repeat(spare, n)  # (rows N,): row j, step k at j N + k
            gradient = np.repeat(spare[:, None] | columns, n, axis=0)  # (rows N, 6)
            held.update(g0=gradient, b=row_mask)
            held.update({"g1": gradient} if self.discrete_cbf else {"f": row_mask})
        return held

    def _cvxpy_problem(self):
        if self._problem is None:
            self._problem = mpc_problem.build_problem(self.shape)
        return self._problem

    def _compile(self) -> conic_map.ConicMap:
        problem, params, variables = self._cvxpy_problem()
        return conic_map.ConicMap.from_problem(problem, params, variables)

    @property
    def problem(self):
        """The cvxpy Problem this controller solves (built on first use; the definition of the QP)."""
        return self._cvxpy_problem()[0]

    # ----------------------------------------------------------------- one control step
    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        n = self.horizon
        times = t + self._offsets
        ref = self.reference.sample(times)
        x = unwrap_heading(x, ref.theta[0])
        d = self._observer.update(x)
        x_ref, u_ref = reference_targets(ref, self.model, self.input_reference)
        np.multiply(x_ref, self._q_scaled[None, :], out=self._qxref_p)
        if self.input_reference:  # else u_ref = 0 and R u_ref stays 0
            np.multiply(u_ref, self._r_scaled[None, :], out=self._rus_p)
        self._x0_p[...] = x
        guess = self._plan.warm_start(x, d)
        if guess is None:
            x_bar, u_bar = rollout_guess(x, ref, n, self.dt, self.model, d)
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
            x_new = np.empty((n + 1, 6))
            x_new[0] = x
            x_new[1:] = self._solution["z"].reshape(n, 6)
            u_new = self._solution["u"].reshape(n, 2).copy()
            accepted = (x_new, u_new, self._accepted_info(status, x_new, u_new))
            if made == rounds:  # no round follows: the change would not be used
                break
            change = max(float(np.max(np.abs(x_new - x_bar))), float(np.max(np.abs(u_new - u_bar))))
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

    def _accepted_info(self, status: str, x_plan: np.ndarray, u_plan: np.ndarray) -> ControlInfo:
        """ControlInfo of a solved round (plan x (N+1, 6), u (N, 2)); keeps its unscaled rows for cbf_rows."""
        if not self._n_rows:
            self._rows = np.zeros((0, self.horizon))
            return ControlInfo(status=status, feasible=True, slack=0.0)
        rows = self._row_values(x_plan, u_plan)
        slack = self._solution["s"].reshape(self._n_rows, self.horizon)
        used = len(self.barriers)
        self._rows = rows[:used] / self._scale[:used]
        rows += slack
        lowest = np.minimum.reduce(rows[:used], axis=1)
        active = tuple(compress(self._names, (lowest <= self.active_tol).tolist()))
        # the solution is finite (_solve checks it): no slack above the tolerance is slack.max() <= SLACK_TOL
        feasible = not np.greater(slack, SLACK_TOL).any()
        applied, predicted = (0.0, 0.0) if feasible else physical_slack(slack[:used], self._scale[:used])
        return ControlInfo(status=status, feasible=feasible, slack=predicted, slack_applied=applied, active=active)

    def _linearise(self, x_bar: np.ndarray, u_bar: np.ndarray, times: np.ndarray, ref, d: np.ndarray) -> None:
        """Write the dynamics and CBF parameters about (x_bar, u_bar) in place; ref: the reference sampled at
        times. One pass over the horizon: the RK4 Jacobians, then every barrier's rows at once, scaled
        (row_scale) straight into the parameter views; spare obstacle rows are never written (0 + s ≥ 0)."""
        n = self.horizon
        x_h = x_bar[:n]
        f_bar, a, b, heading = self._jacobians.linearise(x_h, u_bar, d)
        self._pa_p[...] = a[:, self._varying_a_index[0], self._varying_a_index[1]]
        self._pb_p[...] = b[:, self._varying_b_index[0], self._varying_b_index[1]]
        np.subtract(f_bar - (a @ x_h[:, :, None])[:, :, 0], (b @ u_bar[:, :, None])[:, :, 0], out=self._c_p)
        count = len(self._stack)
        if not count:
            return
        stack, used = self._stack, slice(0, count)
        scale = self._scale[used]
        # np.add.reduce(·, axis=2) is what np.sum calls: the same sums, without its Python wrapper
        if self.discrete_cbf:
            known = {} if self._reference_row is None else {0: (ref.p, ref.velocity, ref.acceleration)}
            h, grad = stack.h_gradient(x_bar, stack.centers(times, known))
            decay = 1.0 - self.gamma
            lin = h - np.add.reduce(np.multiply(grad, x_bar), axis=2)  # h(x) ≈ lin + grad·x
            g1, g0 = grad[:, 1:], -decay * grad[:, :n]
            bb = lin[:, 1:] - decay * lin[:, :n]
            value = np.add.reduce(np.multiply(g0, x_h), axis=2)
            value += bb
            value += np.add.reduce(np.multiply(g1, x_bar[1:]), axis=2)
            row_scale(value, out=scale)
            g1_c = np.multiply(g1, scale[:, :, None], out=self._g1_c[used])
            self._g1_p[used] = g1_c
        else:
            known = {} if self._reference_row is None else {0: (ref.p[:n], ref.velocity[:n], ref.acceleration[:n])}
            value, g0, grad_u = stack.condition_gradients(
                x_h, u_bar, stack.centers(times[:n], known), self.model, d, heading)
            f = grad_u[..., 0]
            g0_x = np.add.reduce(np.multiply(g0, x_h), axis=2)
            f_u = f * u_bar[:, 0]
            bb = value - g0_x
            bb -= f_u
            value = g0_x + bb
            value += f_u
            row_scale(value, out=scale)  # from the row's value at the linearisation point
            np.multiply(f, scale, out=self._f_p[used])
        g0_c = np.multiply(g0, scale[:, :, None], out=self._g0_c[used])
        held = self._held_from
        if np.any(np.abs(g0_c[..., held:]) > 0.0) or (self.discrete_cbf and np.any(np.abs(g1_c[..., held:]) > 0.0)):
            raise RuntimeError(f"a CBF row has a gradient in state entries {held}.. that the QP holds at zero "
                               "(MpcCbf._held): a barrier that depends on them must not be held")
        self._g0_p[used] = g0_c
        np.multiply(bb, scale, out=self._b_p[used])

    def _solve(self) -> str:
        """Solve for the current parameter values; afterwards self._solution holds z, u and s."""
        if self.backend == "direct":
            status = self._qp.solve()
            self.solver_iterations = self._qp.iterations
            if status in _ACCEPTED:
                solution = self._qp.solution
                if not np.isfinite(solution[self._checked]).all():
                    return "solver_error"
                self._solution = {v: solution[sl] for v, sl in self._slices.items()}
            return status
        import cvxpy as cp

        problem, params, variables = self._cvxpy_problem()
        for name, param in params.items():
            param.value = self._p[name]
        try:
            problem.solve(solver=cp.CLARABEL, **self.solver_options)
        except cp.error.SolverError:
            return "solver_error"
        status = str(problem.status)
        self.solver_iterations = problem.solver_stats.num_iters
        if status in _ACCEPTED:
            self._solution = {k: v.value for k, v in variables.items() if k != "x0v"}
            if not all(np.all(np.isfinite(v)) for v in self._solution.values()):
                return "solver_error"
        return status

    def _row_values(self, x_all: np.ndarray, u_plan: np.ndarray) -> np.ndarray:
        """The CBF rows (scaled, without slack) at the solution x_all (N+1, 6), u (N, 2): (rows, N)."""
        values = np.add.reduce(np.multiply(self._g0_c, x_all[:self.horizon]), axis=2)
        values += self._b_p
        if self.discrete_cbf:
            values += np.add.reduce(np.multiply(self._g1_c, x_all[1:]), axis=2)
        else:
            values += self._f_p * u_plan[:, 0]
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
