"""What the convex and the nonlinear MPC-CBF share, so both solve the same problem from the same data:
the targets taken from the reference, the warm start (a rollout at first, then the shifted plan),
the disturbance observer, the row scaling of the CBF conditions and the failure policy.
"""

from __future__ import annotations

import numpy as np

from taxitest.dynamics import ModelParams, rk4_step, rk4_step_floats
from taxitest.frames import unwrap_near
from taxitest.interfaces import ControlInfo

# A CBF row whose value at the linearisation point (the convex MPC) or the warm start (the nonlinear one)
# exceeds this [m²/s² continuous, m² discrete] is divided by value / ROW_SCALE: rows far inside their safe
# set (an obstacle 200 m away: ~10⁶) next to rows of order 1 made Clarabel declare false infeasibility.
# Dividing a row by a positive number leaves its feasible set unchanged; rows at or below ROW_SCALE are
# untouched, so their slack and its penalty mean the same in both controllers.
ROW_SCALE = 100.0
SLACK_TOL = 1e-6  # a scaled row's slack above this was used (at or below it: the solver's tolerance)


def check_weights(Q, R) -> tuple[np.ndarray, np.ndarray]:
    """Q (6 non-negative diagonal weights) and R (2 positive ones) as arrays."""
    q = np.asarray(Q, dtype=float).reshape(-1)
    r = np.asarray(R, dtype=float).reshape(-1)
    if q.shape != (6,) or r.shape != (2,) or np.any(q < 0) or np.any(r <= 0):
        raise ValueError("Q must be 6 non-negative diagonal weights and R 2 positive ones")
    return q, r


def row_scale(value: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The factor each CBF row is multiplied by, from its value at the linearisation point or warm start;
    out: the array to write it into (may be value itself)."""
    factor = np.divide(np.asarray(value, dtype=float), ROW_SCALE, out=out)
    np.maximum(1.0, factor, out=factor)
    return np.divide(1.0, factor, out=factor)


def physical_slack(slack: np.ndarray, factor: np.ndarray) -> tuple[float, float]:
    """(largest slack on the rows of the applied input, k = 0; largest on the prediction's rows, k ≥ 1), each in
    the rows' own units (m²/s² continuous, m² discrete): a scaled row's slack (barriers, N) divided by its row
    factor (row_scale). A slack at or below SLACK_TOL counts as none, so a row far inside its safe set (factor
    ≪ 1) does not turn the solver's tolerance into a large number."""
    used = slack > SLACK_TOL
    if not used.any():  # the common step: no slack used
        return 0.0, 0.0
    physical = np.divide(slack, factor, out=np.zeros(slack.shape), where=used)
    return float(physical[:, :1].max(initial=0.0)), float(physical[:, 1:].max(initial=0.0))


def unwrap_heading(x: np.ndarray, theta_ref: float) -> np.ndarray:
    """The measured state with θ moved to the branch nearest θ_ref (the reference is unwrapped along the route)."""
    x = np.array(x, dtype=float).reshape(6)
    x[4] = unwrap_near(x[4], theta_ref)
    return x


def reference_targets(ref, model: ModelParams, input_reference: bool) -> tuple[np.ndarray, np.ndarray]:
    """(x_ref (N, 6) for k = 1..N, u_ref (N, 2) for k = 0..N−1) from the reference sampled at t + k dt, k = 0..N.

    x_ref is [p_ref, v_ref, θ_ref, κ s_ref]; u_ref is zero (the paper penalises u itself) unless
    input_reference, then u_F,ref = m (a_ref + (f0/m) v_ref)·T, the force that holds the reference.
    """
    x_ref = np.empty((len(ref.theta) - 1, 6))
    x_ref[:, 0:2] = ref.p[1:]
    x_ref[:, 2:4] = ref.velocity[1:]
    x_ref[:, 4] = ref.theta[1:]
    np.multiply(np.asarray(ref.curvature)[1:], np.asarray(ref.speed)[1:], out=x_ref[:, 5])  # ω_ref = κ s_ref
    u_ref = np.zeros((len(x_ref), 2))
    if input_reference:
        tangent = np.column_stack([np.cos(ref.theta[:-1]), np.sin(ref.theta[:-1])])
        drive = model.mass * np.asarray(ref.acceleration[:-1]) + model.friction * np.asarray(ref.velocity[:-1])
        u_ref[:, 0] = np.clip(np.sum(drive * tangent, axis=1), model.force_min, model.force_max)
    return x_ref, u_ref


def rollout_guess(x: np.ndarray, ref, horizon: int, dt: float, model: ModelParams, d) -> tuple[np.ndarray, np.ndarray]:
    """First step's plan: hold the force that balances friction at the reference speed, no torque."""
    force = np.clip(model.friction * float(np.max(ref.speed)), model.force_min, model.force_max)
    u_bar = np.tile([force, 0.0], (horizon, 1))
    x_bar = [x]
    for k in range(horizon):
        x_bar.append(rk4_step(x_bar[-1], u_bar[k], dt, model, d))
    return np.array(x_bar), u_bar


def shifted_plan(plan_x: np.ndarray, plan_u: np.ndarray, x: np.ndarray, dt: float, model: ModelParams, d):
    """The previous plan one step on: the measured state first, the last input held for the new tail step."""
    u_bar = np.empty_like(plan_u)
    u_bar[:-1] = plan_u[1:]
    u_bar[-1] = plan_u[-1]
    x_bar = np.empty_like(plan_x)
    x_bar[0] = x
    x_bar[1:-1] = plan_x[2:]
    x_bar[-1] = rk4_step(plan_x[-1], plan_u[-1], dt, model, d)
    return x_bar, u_bar


def set_up_shared(ctrl, model: ModelParams, reference, obstacles, dt: float, w: float, options, changes: dict,
                  max_obstacles: int | None, active_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Give an MPC controller (convex or nonlinear) what both build alike from their arguments: the checked
    options, the barriers (corridor first) with spare obstacle rows up to max_obstacles, the observer and the
    plan keeper. Returns the checked weights (q, r)."""
    from taxitest.control.barrier_set import make_barriers
    from taxitest.control.mpc_options import check_problem, mpc_options

    o = mpc_options(options, changes)
    q, r = check_weights(o.q_diag, o.r_diag)
    check_problem(o, dt)
    ctrl.options = o
    ctrl.model = model
    ctrl.reference = reference
    ctrl.obstacles = list(obstacles)
    ctrl.horizon = int(o.horizon)
    ctrl.dt = float(dt)
    ctrl.discrete_cbf = bool(o.discrete_cbf)
    ctrl.gamma = float(o.gamma)
    ctrl.active_tol = float(active_tol)
    ctrl.input_reference = bool(o.input_reference)
    n_obs = len(ctrl.obstacles) if max_obstacles is None else int(max_obstacles)
    if n_obs < len(ctrl.obstacles):
        raise ValueError(f"max_obstacles={n_obs} is below the {len(ctrl.obstacles)} obstacles given")
    ctrl.barriers = make_barriers(
        reference, ctrl.obstacles, w=w, alpha_ref=o.alpha_ref, alpha_obs=o.alpha_obs, reference_cbf=o.reference_cbf
    )
    ctrl._reference_row = 0 if o.reference_cbf else None  # make_barriers puts the corridor first
    # spare obstacle rows (max_obstacles) are copies of no barrier: factor 0, so only s >= 0 remains
    ctrl._n_rows = len(ctrl.barriers) + (n_obs - len(ctrl.obstacles))
    ctrl._observer = DisturbanceObserver(model, ctrl.dt, o.observer_gain)
    ctrl._plan = PlanKeeper(model, ctrl.horizon, ctrl.dt)
    ctrl._rows = None  # the accepted plan's CBF rows before scaling, (barriers, N)
    ctrl._obstacle_slack_weight = None if o.obstacle_slack_weight is None else float(o.obstacle_slack_weight)
    return q, r


class DisturbanceObserver:
    """d̂ ← d̂ + L m (v_meas − v_pred)/dt: how the measured velocity departs from the model's one-step
    prediction, blamed on an unknown constant force (offset-free MPC). gain L = 0 keeps d̂ = 0."""

    def __init__(self, model: ModelParams, dt: float, gain: float):
        if not 0.0 <= gain <= 1.0:
            raise ValueError(f"observer_gain must be in [0, 1], got {gain}")
        self.model, self.dt, self.gain = model, float(dt), float(gain)
        self.estimate = np.zeros(2)  # d̂ [N]
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def update(self, x: np.ndarray) -> np.ndarray:
        """d̂ after measuring x (the state one dt after the last remembered (x, u)). The prediction is rk4_step's
        of one state (rk4_step_floats) and the update its two components in floats: the same operations in the
        same order as the array form, so the same floats, with fewer numpy calls."""
        if self.gain > 0.0 and self._last is not None:
            x_prev, u_prev = self._last
            state = x_prev.tolist()
            state[4] = float(unwrap_near(x_prev[4], x[4]))  # same branch of θ as the measurement
            d = self.estimate
            _, _, vx, vy, _, _ = rk4_step_floats(state, float(u_prev[0]), float(u_prev[1]), self.dt, self.model,
                                                 float(d[0]), float(d[1]))
            gain = self.gain * self.model.mass
            self.estimate = np.array([d[0] + gain * (x[2] - vx) / self.dt, d[1] + gain * (x[3] - vy) / self.dt])
        return self.estimate

    def remember(self, x: np.ndarray, u: np.ndarray) -> None:
        self._last = (x.copy(), np.array(u, dtype=float))


class PlanKeeper:
    """The last accepted plan and the failure policy (never silent).

    When a solve fails, the step applies the next input of the shifted previous plan and reports
    "<status>:previous_plan"; once the plan is used up (N consecutive failures) it brakes: u_F = force_min,
    u_τ opposing the yaw rate, reported "<status>:brake". Either way ControlInfo.feasible is False.
    """

    def __init__(self, model: ModelParams, horizon: int, dt: float):
        self.model, self.horizon, self.dt = model, horizon, dt
        self.x: np.ndarray | None = None  # (N+1, 6)
        self.u: np.ndarray | None = None  # (N, 2)
        self._age = 0

    def accept(self, x_plan: np.ndarray, u_plan: np.ndarray) -> None:
        self.x, self.u, self._age = x_plan, u_plan, 0

    def warm_start(self, x: np.ndarray, d) -> tuple[np.ndarray, np.ndarray] | None:
        """The shifted plan about the measured x, or None before the first accepted plan."""
        if self.u is None:
            return None
        return shifted_plan(self.x, self.u, x, self.dt, self.model, d)

    def fallback(self, x: np.ndarray, status: str, d) -> tuple[np.ndarray, ControlInfo]:
        m = self.model
        if self.u is not None and self._age + 1 < self.horizon:
            self._age += 1
            self.x, self.u = shifted_plan(self.x, self.u, x, self.dt, m, d)
            u = self.u[0].copy()
            outcome = "previous_plan"
        else:
            self.x = self.u = None
            torque = np.clip(-m.yaw_inertia * x[5] / self.dt, m.torque_min, m.torque_max)
            u = np.array([m.force_min, torque])
            outcome = "brake"
        return u, ControlInfo(status=f"{status}:{outcome}", feasible=False, slack=float("nan"),
                              slack_applied=float("nan"))

    def predicted(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last accepted plan (states (N+1, 6), inputs (N, 2)); None before the first."""
        if self.x is None:
            return None
        return self.x.copy(), self.u.copy()
