"""Nonlinear MPC-CBF: the convex controller's problem (taxitest.control.mpc_cbf) without linearisation,
built once with CasADi and solved by IPOPT. It is the reference the fast controller is judged against.

    min  Σ_{k=1..N} (x_k − x_ref,k)ᵀQ(x_k − x_ref,k) + Σ_{k=0..N−1} (u_k − u_ref,k)ᵀR(u_k − u_ref,k) + ρ Σ s
    s.t. x_0 = x(t),  x_{k+1} = RK4(x_k, u_k, d̂)                     (taxitest.dynamics.rk4 / vector_field)
         σ_jk c_j(x_k, u_k) + s_jk ≥ 0,  s ≥ 0                         (DiscBarrier.condition_terms, k = 0..N−1)
         u_min ≤ u_k ≤ u_max,  |ω_k| ≤ ω_max,  ‖v_k‖² ≤ v_max²         (k ≥ 1 for the states)

The same model, RK4 step, cost, bounds, HOCBF rows (or, with discrete_cbf, h(x_{k+1}) − (1 − γ) h(x_k)),
slack, observer, row scaling and failure policy as the convex controller (taxitest.control.mpc_parts);
the dynamics and barriers are the written forms in taxitest.dynamics and taxitest.barriers traced with
CasADi symbols, not a copy. σ_jk is the row scaling of taxitest.control.mpc_parts (computed at the warm
start), times 0 for obstacle rows allocated but unused.

Built once: nlpsol with one parameter vector (measured state, reference window, u_ref, d̂, each barrier's
centre (position, velocity, acceleration) at t + k dt, row factors); each step only sets values. IPOPT
starts from the shifted previous plan (a rollout on the first step), primal warm start only.
"""

from __future__ import annotations

import signal
import threading
import time
from typing import Sequence

import casadi as ca
import numpy as np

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
from taxitest.dynamics import ModelParams, rk4, vector_field
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle

# IPOPT return status -> the cvxpy-style names both controllers report
_STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "optimal_inaccurate",
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iterations",
    "Maximum_CpuTime_Exceeded": "max_time",
    "Restoration_Failed": "restoration_failed",
    "Search_Direction_Becomes_Too_Small": "insufficient_progress",
    "Diverging_Iterates": "diverging",
    "Invalid_Number_Detected": "solver_error",
}
_ACCEPTED = ("optimal", "optimal_inaccurate")
DEFAULT_IPOPT_OPTIONS = {"max_iter": 300, "tol": 1e-8}


class NonlinearMpcCbf:
    """MPC-CBF solved as a nonlinear program by IPOPT. Call make_step(t, x) every dt [s].

    The arguments are MpcCbf's (the same MpcCbfOptions; its SQP options do not apply, nor the Clarabel
    settings); ipopt_options: IPOPT settings by name (default DEFAULT_IPOPT_OPTIONS).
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
        active_tol: float = 1e-3,
        ipopt_options: dict | None = None,
        **changes,
    ):
        q, r = set_up_shared(self, model, reference, obstacles, dt, w, options, changes, max_obstacles, active_tol)
        o = self.options
        options = dict(DEFAULT_IPOPT_OPTIONS)
        options.update(ipopt_options or {})
        self._build(q, r, float(o.slack_weight), options)

    @property
    def disturbance(self) -> np.ndarray:
        """d̂ [N], the observer's estimate (stays 0 when it is off)."""
        return self._observer.estimate

    # ----------------------------------------------------------------- problem, built once
    def _build(self, q: np.ndarray, r: np.ndarray, slack_weight: float, ipopt_options: dict) -> None:
        n, m, rows = self.horizon, self.model, self._n_rows
        scale = max(q.max(), r.max())  # the convex controller's cost normalisation
        # parameters, each an SX matrix; packed into one vector column by column (order "F")
        self._param_shapes = {"x0": (6, 1), "x_ref": (6, n), "u_ref": (2, n), "d": (2, 1),
                              "center": (6 * max(rows, 1), n + 1), "factor": (max(rows, 1), n)}
        sym = {name: ca.SX.sym(name, *shape) for name, shape in self._param_shapes.items()}
        X = ca.SX.sym("X", 6, n)  # x_1..x_N
        U = ca.SX.sym("U", 2, n)
        S = ca.SX.sym("S", rows, n)
        d = sym["d"]
        states = [sym["x0"]] + [X[:, k] for k in range(n)]  # x_0..x_N

        def step(x, u):
            return rk4(lambda s: ca.vertcat(*vector_field(s, u, m, d, cos=ca.cos, sin=ca.sin)), x, self.dt)

        dynamics = [X[:, k] - step(states[k], U[:, k]) for k in range(n)]
        cost = 0
        for k in range(n):
            ex = X[:, k] - sym["x_ref"][:, k]
            eu = U[:, k] - sym["u_ref"][:, k]
            cost += ca.dot(ca.DM(q / scale) * ex, ex) + ca.dot(ca.DM(r / scale) * eu, eu)
        row_values = []  # unscaled rows, (rows, N) in order j, k
        for j in range(rows):
            barrier = self.barriers[j] if j < len(self.barriers) else None
            for k in range(n):
                if barrier is None:
                    row_values.append(ca.SX(0.0))
                    continue
                centers = [_center(sym["center"], j, kk) for kk in (k, k + 1)]
                if self.discrete_cbf:
                    decay = 1.0 - self.gamma
                    value = barrier.h_terms(states[k + 1], centers[1]) - decay * barrier.h_terms(states[k], centers[0])
                else:
                    value = barrier.condition_terms(states[k], U[:, k], centers[0], m, d, cos=ca.cos, sin=ca.sin)
                row_values.append(value)
        g = list(dynamics)
        lbg = [np.zeros(6 * n)]
        ubg = [np.zeros(6 * n)]
        if rows:
            if self._obstacle_slack_weight is None:
                cost += (slack_weight / scale) * ca.sum1(ca.vec(S))
            else:  # obstacle rows weigh more (as MpcCbf): the corridor gives way first
                weights = np.full(rows, self._obstacle_slack_weight)
                if self._reference_row is not None:
                    weights[self._reference_row] = slack_weight
                cost += ca.sum1(ca.vec(ca.DM(weights / scale)[:, [0] * n] * S))
            rows_matrix = ca.reshape(ca.vertcat(*row_values), n, rows).T  # (rows, N)
            g.append(ca.vec(sym["factor"][:rows, :] * rows_matrix + S))
            lbg.append(np.zeros(rows * n))
            ubg.append(np.full(rows * n, np.inf))
        else:
            rows_matrix = ca.SX(0, n)
        speed = ca.vertcat(*[X[2, k] ** 2 + X[3, k] ** 2 for k in range(n)])
        g.append(speed)
        lbg.append(np.full(n, -np.inf))
        ubg.append(np.full(n, m.max_speed**2))
        self._w = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S))
        p = ca.vertcat(*[ca.vec(sym[name]) for name in self._param_shapes])
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        # bounds on the decision vector, laid out like self._w
        lbx_x = np.full((6, n), -np.inf)
        ubx_x = np.full((6, n), np.inf)
        lbx_x[5], ubx_x[5] = -m.max_yaw_rate, m.max_yaw_rate
        lbx_u = np.tile([[m.force_min], [m.torque_min]], (1, n))
        ubx_u = np.tile([[m.force_max], [m.torque_max]], (1, n))
        self._lbx = np.concatenate([lbx_x.ravel("F"), lbx_u.ravel("F"), np.zeros(rows * n)])
        self._ubx = np.concatenate([ubx_x.ravel("F"), ubx_u.ravel("F"), np.full(rows * n, np.inf)])
        options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
        options.update({f"ipopt.{k}": v for k, v in ipopt_options.items()})
        self.solver = ca.nlpsol("mpc_cbf", "ipopt", {"x": self._w, "p": p, "f": cost, "g": ca.vertcat(*g)}, options)
        self._rows_fn = ca.Function("rows", [self._w, p], [rows_matrix])
        self._slack_index = slice(8 * n, 8 * n + rows * n)
        self.solver_iterations = 0

    # ----------------------------------------------------------------- one control step
    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        n = self.horizon
        times = t + self.dt * np.arange(n + 1)
        ref = self.reference.sample(times)
        x = unwrap_heading(x, ref.theta[0])
        d = self._observer.update(x)
        x_ref, u_ref = reference_targets(ref, self.model, self.input_reference)
        guess = self._plan.warm_start(x, d)
        if guess is None:
            guess = rollout_guess(x, ref, n, self.dt, self.model, d)
        x_bar, u_bar = guess
        values = {"x0": x, "x_ref": x_ref.T, "u_ref": u_ref.T, "d": d, "center": self._centers(times, ref),
                  "factor": np.zeros(self._param_shapes["factor"])}
        w0 = np.concatenate([x_bar[1:].T.ravel("F"), u_bar.T.ravel("F"), np.zeros(self._n_rows * n)])
        if self._n_rows:
            values["factor"][: self._n_rows] = row_scale(np.asarray(self._rows_fn(w0, self._pack(values))))
            values["factor"][len(self.barriers): self._n_rows] = 0.0
        p = self._pack(values)
        result = self._solve(x0=w0, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        stats = self.solver.stats()
        self.solver_iterations = int(stats.get("iter_count", 0))
        status = _STATUS.get(stats.get("return_status", ""), str(stats.get("return_status", "solver_error")).lower())
        w_opt = np.asarray(result["x"]).reshape(-1)
        if status in _ACCEPTED and not np.all(np.isfinite(w_opt)):
            status = "solver_error"
        if status in _ACCEPTED:
            x_plan = np.vstack([x[None, :], w_opt[: 6 * n].reshape(n, 6)])
            u_plan = w_opt[6 * n: 8 * n].reshape(n, 2)
            self._plan.accept(x_plan, u_plan)
            u = u_plan[0].copy()
            info = self._accepted_info(status, w_opt, p, values["factor"])
        else:
            self._rows = None
            u, info = self._plan.fallback(x, status, d)
        info.iterations = self.solver_iterations
        info.solve_ms = 1e3 * (time.perf_counter() - start)
        self._observer.remember(x, u)
        return u, info

    def predicted(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last accepted plan (states (N+1, 6), inputs (N, 2)); None before the first."""
        return self._plan.predicted()

    def _solve(self, **arguments) -> dict:
        """IPOPT, with Ctrl-C held until the solve returns and then raised as KeyboardInterrupt.

        CasADi turns a SIGINT inside IPOPT into a failed solve ("NonIpopt_Exception_Thrown") and goes on,
        which would keep a run going that the user stopped; any other exception inside CasADi is a fault.
        """
        if threading.current_thread() is not threading.main_thread():
            result = self.solver(**arguments)
        else:
            caught = []
            previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
            try:
                result = self.solver(**arguments)
            finally:
                signal.signal(signal.SIGINT, previous)
            if caught:
                raise KeyboardInterrupt
        if self.solver.stats().get("return_status") == "NonIpopt_Exception_Thrown":
            raise RuntimeError("IPOPT stopped on an exception inside CasADi (see the warning above)")
        return result

    def cbf_rows(self) -> np.ndarray | None:
        """The last accepted plan's CBF rows, unscaled and without slack: (barriers, N) (as MpcCbf.cbf_rows,
        here the exact nonlinear rows). None after a failure."""
        return None if self._rows is None else self._rows.copy()

    def _accepted_info(self, status: str, w_opt: np.ndarray, p, factor: np.ndarray) -> ControlInfo:
        n = self.horizon
        if not self._n_rows:
            self._rows = np.zeros((0, n))
            return ControlInfo(status=status, feasible=True, slack=0.0)
        rows = np.asarray(self._rows_fn(w_opt, p)).reshape(self._n_rows, n)
        slack = np.maximum(w_opt[self._slack_index].reshape(n, self._n_rows).T, 0.0)
        used = len(self.barriers)
        self._rows = rows[:used]
        scaled = factor[: self._n_rows] * rows + slack
        active = tuple(b.name for j, b in enumerate(self.barriers) if scaled[j].min() <= self.active_tol)
        applied, predicted = physical_slack(slack[:used], factor[:used])
        return ControlInfo(status=status, feasible=float(slack.max()) <= SLACK_TOL, slack=predicted,
                           slack_applied=applied, active=active)

    def _centers(self, times: np.ndarray, ref) -> np.ndarray:
        """Each barrier's centre (position, velocity, acceleration) at t + k dt, k = 0..N: (6·rows, N+1)."""
        out = np.zeros(self._param_shapes["center"])
        for j, barrier in enumerate(self.barriers):
            if j == self._reference_row:
                c, c_dot, c_ddot = ref.p, ref.velocity, ref.acceleration
            else:
                c, c_dot, c_ddot = barrier.center(times)
            out[6 * j: 6 * j + 6] = np.column_stack([c, c_dot, c_ddot]).T
        return out

    def _pack(self, values: dict) -> np.ndarray:
        return np.concatenate([np.reshape(np.asarray(values[name], dtype=float), shape).ravel("F")
                               for name, shape in self._param_shapes.items()])


def _center(center, j: int, k: int):
    """Barrier j's (c, ċ, c̈) at step k from the centre parameter, as pairs of symbols."""
    col = center[6 * j: 6 * j + 6, k]
    return (col[0], col[1]), (col[2], col[3]), (col[4], col[5])
