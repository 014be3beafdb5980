"""The paper's unicycle model (eq. unicycle_dyn): one definition for the controllers and the unicycle plant.

State x = [p_x, p_y, v_x, v_y, θ, ω] ([m], [m/s], [rad], [rad/s]); input u = [u_F, u_τ] ([N], [N m]).

    ṗ = v
    v̇ = −(f0/m) v + (u_F/m) e(θ) + d/m        e(θ) = [cos θ, sin θ]
    θ̇ = ω
    ω̇ = u_τ / I

d [N] is the disturbance force (crosswind) that the plant applies and the controller does not know.
Every function takes its parameters explicitly and works on one state or on a batch: x (..., 6),
u (..., 2), so a whole MPC horizon is linearised in one call. v̇ is written once, in acceleration();
the barriers, the controllers, the plants and the JSBSim adapter call it. vector_field gives the whole ẋ
from it and rk4 the RK4 tableau, both in arithmetic only, so the nonlinear MPC traces the same model
with CasADi symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

STATE_SIZE = 6
INPUT_SIZE = 2


def _key(default: float, low: float, high: float):
    """A ModelParams field with the range [low, high] a descriptor or scenario may give it: far beyond any
    aircraft (an A380 is 575 t), it keeps every number finite and physical."""
    return field(default=default, metadata={"low": low, "high": high})


@dataclass(frozen=True)
class ModelParams:
    """The unicycle model of the paper (eq. unicycle_dyn), in SI units.

    The defaults are the paper's unit-mass unicycle and are written only here: the bundled
    aircraft/unicycle.toml takes them as they are; an aircraft descriptor's [model] and a scenario's
    [model] override them key by key (taxitest.aircraft.read_model), each within its range (model_bounds).
    "code" below is the authors' public code (only its numbers are used).
    """

    mass: float = _key(1.0, 1e-6, 1e6)  # m [kg]; paper: m = 1
    yaw_inertia: float = _key(1.0, 1e-9, 1e10)  # I [kg m²]; paper: I0 = 1 (code: 0.2)
    friction: float = _key(0.3, 0.0, 1e6)  # f0 [N s/m]; code: linear drag 0.3 (the paper gives none)
    force_min: float = _key(0.0, -1e7, 1e7)  # [N]; paper: u_F in [0, 4] (code: [-3, 3])
    force_max: float = _key(4.0, -1e7, 1e7)  # [N]
    torque_min: float = _key(-10.0, -1e10, 1e10)  # [N m]; paper and code: u_τ in [-10, 10]
    torque_max: float = _key(10.0, -1e10, 1e10)  # [N m]
    # [rad/s]; ours: the paper has no limit, and the code's 0.5 cannot fly its own 5 m fillets at 3 m/s (0.6)
    max_yaw_rate: float = _key(1.0, 0.0, 10.0)
    max_speed: float = _key(10.0, 0.0, 100.0)  # [m/s]; ours


def model_bounds() -> dict[str, tuple[float, float]]:
    """Each ModelParams key with its range (low, high), in field order."""
    return {f.name: (f.metadata["low"], f.metadata["high"]) for f in fields(ModelParams)}


def acceleration_terms(u_f, params: ModelParams, d=0.0):
    """(c_v [1/s], c_e [m/s²], c_0 [m/s²]) of the model's acceleration v̇ = c_v v + c_e e + c_0: c_v = −f0/m,
    c_e = u_F/m, c_0 = d/m, written only here. u_F [N] and d [N] as in acceleration(); c_v is a float."""
    return -(params.friction / params.mass), u_f / params.mass, d / params.mass


def acceleration(v, e, u_f, params: ModelParams, d=0.0):
    """v̇ = −(f0/m) v + (u_F/m) e + d/m [m/s²]: the model's acceleration, the affine form of acceleration_terms.

    v [m/s] the velocity, e the heading's unit vector e(θ) = (cos θ, sin θ), u_F [N], d [N] the disturbance
    force: arrays (..., 2) with u_F (..., 1), or one component of v, e and d at a time as plain floats
    (the per-step scalar code). Along the heading (v = u e, e·e = 1) it is the model's longitudinal
    acceleration (u_F − f0 u)/m with v = u, e = 1.
    """
    c_v, c_e, c_0 = acceleration_terms(u_f, params, d)
    return c_v * v + c_e * e + c_0


def vector_field(x, u, params: ModelParams, d=(0.0, 0.0), *, cos=math.cos, sin=math.sin):
    """ẋ = f(x, u, d) as a tuple of its six components, from acceleration().

    x, u, d are indexed by component only (x[4] is θ), so they may be lists of floats, numpy arrays with the
    component axis first, or CasADi symbols; cos and sin are the matching functions (math, numpy, casadi).
    """
    return (x[2], x[3], acceleration(x[2], cos(x[4]), u[0], params, d[0]),
            acceleration(x[3], sin(x[4]), u[0], params, d[1]), x[5], u[1] / params.yaw_inertia)


def rk4(f, x, dt: float):
    """One classical Runge-Kutta step of ẋ = f(x) over dt [s], in the stage arithmetic only (x and f(x)
    support + and * by a float: numpy arrays, CasADi symbols)."""
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def heading_vector(theta):
    """e(θ) = [cos θ, sin θ] with shape theta.shape + (2,)."""
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def derivative(x, u, params: ModelParams, d=(0.0, 0.0)):
    """ẋ = f(x, u, d) for x (..., 6), u (..., 2), d (2,) or (..., 2) [N]."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    d = np.asarray(d, dtype=float)
    theta = x[..., 4]
    if x.ndim >= u.ndim and x.ndim >= d.ndim:
        out = np.empty_like(x)  # the common case; broadcast_shapes costs more than the arithmetic
    else:
        out = np.empty(np.broadcast_shapes(x.shape[:-1], u.shape[:-1], d.shape[:-1]) + (6,))
    out[..., 0:2] = x[..., 2:4]
    out[..., 2] = acceleration(x[..., 2], np.cos(theta), u[..., 0], params, d[..., 0])
    out[..., 3] = acceleration(x[..., 3], np.sin(theta), u[..., 0], params, d[..., 1])
    out[..., 4] = x[..., 5]
    out[..., 5] = u[..., 1] / params.yaw_inertia
    return out


def derivative_jacobians(x, u, params: ModelParams):
    """(∂f/∂x (..., 6, 6), ∂f/∂u (..., 6, 2)); the disturbance is additive so it does not appear."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    m, k = params.mass, params.friction / params.mass
    cos_t, sin_t = np.cos(x[..., 4]), np.sin(x[..., 4])
    fx = np.zeros(batch + (6, 6))
    fx[..., 0, 2] = 1.0
    fx[..., 1, 3] = 1.0
    fx[..., 2, 2] = -k
    fx[..., 3, 3] = -k
    fx[..., 2, 4] = -u[..., 0] * sin_t / m
    fx[..., 3, 4] = u[..., 0] * cos_t / m
    fx[..., 4, 5] = 1.0
    fu = np.zeros(batch + (6, 2))
    fu[..., 2, 0] = cos_t / m
    fu[..., 3, 0] = sin_t / m
    fu[..., 5, 1] = 1.0 / params.yaw_inertia
    return fx, fu


def rk4_step(x, u, dt: float, params: ModelParams, d=(0.0, 0.0)):
    """One classical Runge-Kutta step of length dt [s] holding u and d."""
    x = np.asarray(x, dtype=float)
    if x.shape == (STATE_SIZE,) and np.shape(u) == (INPUT_SIZE,) and np.shape(d) == (2,):
        return _rk4_step_single(x, u, dt, params, d)
    return rk4(lambda s: derivative(s, u, params, d), x, dt)


def _rk4_step_single(x: np.ndarray, u, dt: float, params: ModelParams, d) -> np.ndarray:
    """rk4_step of one state (6,): rk4_step_floats, ~10x fewer numpy calls than the array form."""
    return np.array(rk4_step_floats(x.tolist(), float(u[0]), float(u[1]), dt, params, float(d[0]), float(d[1])))


def rk4_step_floats(x, force: float, torque: float, dt: float, params: ModelParams, dx: float = 0.0,
                    dy: float = 0.0, steps: int = 1) -> tuple[float, float, float, float, float, float]:
    """steps classical RK4 steps of length dt [s] of one state in plain floats (one by default): x the six state
    values, u = (force [N], torque [N m]) and d = (dx, dy) [N] held. The stages of rk4 written out per
    component, v̇ in acceleration()'s affine form with acceleration_terms' coefficients: the same operations in
    the same order as the array form, so the same floats, without numpy's per-call cost (the unicycle plant
    steps at 100 Hz, the EKF's mean follows it)."""
    cos, sin = math.cos, math.sin
    px, py, vx, vy, th, om = x
    c_v, c_e, c_x = acceleration_terms(force, params, dx)
    c_y = acceleration_terms(force, params, dy)[2]
    beta = torque / params.yaw_inertia  # ω̇, constant over the step
    half = 0.5 * dt
    w = dt / 6.0
    # ω's stages do not depend on the state: ω + ½dt β at stages 2 and 3 (one float), ω + dt β at stage 4, and
    # the step's change w (β + 2β + 2β + β), each formed once as the written-out stages form it
    om_half, om_full, om_step = half * beta, dt * beta, w * (beta + 2.0 * beta + 2.0 * beta + beta)
    for _ in range(steps):
        # stage derivatives (ṗ, v̇, θ̇, ω̇) = (v, acceleration, ω, τ/I)
        a1x, a1y = c_v * vx + c_e * cos(th) + c_x, c_v * vy + c_e * sin(th) + c_y
        om2 = om + om_half  # = ω at stage 3 too
        v2x, v2y, th2 = vx + half * a1x, vy + half * a1y, th + half * om
        a2x, a2y = c_v * v2x + c_e * cos(th2) + c_x, c_v * v2y + c_e * sin(th2) + c_y
        v3x, v3y, th3 = vx + half * a2x, vy + half * a2y, th + half * om2
        a3x, a3y = c_v * v3x + c_e * cos(th3) + c_x, c_v * v3y + c_e * sin(th3) + c_y
        v4x, v4y, th4 = vx + dt * a3x, vy + dt * a3y, th + dt * om2
        a4x, a4y = c_v * v4x + c_e * cos(th4) + c_x, c_v * v4y + c_e * sin(th4) + c_y
        px, py = px + w * (vx + 2.0 * v2x + 2.0 * v3x + v4x), py + w * (vy + 2.0 * v2y + 2.0 * v3y + v4y)
        vx, vy = vx + w * (a1x + 2.0 * a2x + 2.0 * a3x + a4x), vy + w * (a1y + 2.0 * a2y + 2.0 * a3y + a4y)
        twice = 2.0 * om2
        th, om = th + w * (om + twice + twice + (om + om_full)), om + om_step
    return px, py, vx, vy, th, om


_STAGE_C = (0.0, 0.5, 0.5, 1.0)  # RK4 stage offsets c_i
_STAGE_W = (1.0, 2.0, 2.0, 1.0)  # RK4 stage weights w_i
_STAGE_W_ARRAY = np.array(_STAGE_W)
_NORMAL_SIGN = np.array([-1.0, 1.0])  # (cos, sin) reversed times this = (−sin, cos)


def rk4_step_jacobians(x, u, dt: float, params: ModelParams, d=(0.0, 0.0)):
    """x⁺ = rk4_step(x, u) and its exact Jacobians A = ∂x⁺/∂x (..., 6, 6), B = ∂x⁺/∂u (..., 6, 2).

    Rk4Jacobians(dt, params) does the work; an MPC keeps one and calls it every step."""
    x_next, a, b, _ = Rk4Jacobians(dt, params).linearise(x, u, d)
    return x_next, a, b


class Rk4Jacobians:
    """x⁺ = rk4_step(x, u) and its exact Jacobians for one step length dt [s] and one model, with the
    constant tables made once (an MPC linearises its horizon every control step).

    The chain rule through the four stages (stage i at x_i = x + c_i dt k_{i−1}), written out for this
    model rather than as 6×6 products (numpy's per-call cost dominates on a 20-step horizon). Only
    θ_i enters nonlinearly; with a = u_F/m, e_i = e(θ_i), g_i = a ∂e/∂θ(θ_i), k = f0/m, h = dt:
    ∂k_i^v/∂v = r_i I (r_1 = −k, r_i = −k(1 + c_i h r_{i−1})), and the velocity stages' derivatives
    z_i with respect to (θ, ω, u_F, u_τ) follow z_i = −k c_i h z_{i−1} + drive_i with drive_i =
    (g_i, c_i h g_i, e_i/m, c_i h c_{i−1} h g_i / I); the position stages' are c_i h z_{i−1}.
    """

    def __init__(self, dt: float, params: ModelParams):
        h = float(dt)
        m, inertia = params.mass, params.yaw_inertia
        k = params.friction / m
        c, w = _STAGE_C, _STAGE_W
        self.params, self.h = params, h
        self._m, self._inertia, self._k = m, inertia, k
        # ω̇ = β is constant over the step, so the stages' headings are explicit: θ_i = θ + α_i ω + γ_i β
        self._alpha = np.array([0.0, 0.5 * h, 0.5 * h, h])
        self._gamma = np.array([0.0, 0.0, 0.25 * h * h, 0.5 * h * h])
        self._shifts = [c[i] * h for i in range(4)]  # c_i h
        self._h6 = h / 6.0
        self._h3 = 3.0 * h
        self._coef = np.array([[1.0, c[i] * h, 0.0, c[i] * h * c[i - 1] * h / inertia if i >= 2 else 0.0]
                               for i in range(4)])
        self._damping = [(-k * c[i] * h) for i in range(4)]  # z_i += this z_{i−1}
        r = [-k]
        for i in (1, 2, 3):
            r.append(-k * (1.0 + c[i] * h * r[-1]))
        self._weights = np.array([[h / 6.0 * w[i] for i in range(4)],  # velocity rows: Σ w_i z_i
                                  [h / 6.0 * w[i + 1] * c[i + 1] * h if i < 3 else 0.0 for i in range(4)]])  # positions
        a_const = np.eye(6)
        a_const[0, 2] = a_const[1, 3] = h / 6.0 * (w[0] + sum(w[i] * (1.0 + c[i] * h * r[i - 1]) for i in (1, 2, 3)))
        a_const[2, 2] = a_const[3, 3] = 1.0 + h / 6.0 * sum(w[i] * r[i] for i in range(4))
        a_const[4, 5] = h
        self._a_const = a_const
        self._b_theta = 0.5 * h * h / inertia  # ∂θ⁺/∂u_τ
        self._b_omega = h / inertia  # ∂ω⁺/∂u_τ

    def linearise(self, x, u, d=(0.0, 0.0)):
        """(x⁺ (..., 6), A (..., 6, 6), B (..., 6, 2), e(θ) (..., 2)) for x (..., 6), u (..., 2), d [N];
        e(θ) = (cos θ, sin θ) of the given states, which the CBF rows need too."""
        params = self.params
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        d = np.asarray(d, dtype=float)
        batch = x.shape[:-1] if x.shape[:-1] == u.shape[:-1] else np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        h, m = self.h, self._m
        shifts = self._shifts
        if x.shape[:-1] != batch:
            x = np.broadcast_to(x, batch + (6,))
        if u.shape[:-1] != batch:
            u = np.broadcast_to(u, batch + (2,))
        theta, omega = x[..., 4], x[..., 5]
        force = u[..., 0] / m
        beta = u[..., 1] / self._inertia
        stage_col = (4,) + (1,) * len(batch)
        thetas = theta + self._alpha.reshape(stage_col) * omega + self._gamma.reshape(stage_col) * beta
        heading = np.empty((4,) + batch + (2,))  # e_i
        heading[..., 0] = np.cos(thetas)
        heading[..., 1] = np.sin(thetas)
        normal = heading[..., ::-1] * _NORMAL_SIGN  # ∂e/∂θ at θ_i
        # stages of (p, v): st[i] = (v_i, k^v_i), v_i = v + c_i h k^v_{i−1}
        v0 = x[..., 2:4]
        u_f = u[..., 0:1]
        st = np.empty((4,) + batch + (4,))
        st[0, ..., 0:2] = v0
        st[0, ..., 2:4] = acceleration(v0, heading[0], u_f, params, d)
        for i in (1, 2, 3):
            st[i, ..., 0:2] = v0 + shifts[i] * st[i - 1, ..., 2:4]
            st[i, ..., 2:4] = acceleration(st[i, ..., 0:2], heading[i], u_f, params, d)
        x_next = np.empty(np.broadcast_shapes(batch, d.shape[:-1]) + (6,))
        x_next[..., 0:4] = x[..., 0:4] + (_STAGE_W_ARRAY @ st.reshape(4, -1)).reshape(st.shape[1:]) * self._h6
        x_next[..., 4] = theta + self._h6 * (6.0 * omega + self._h3 * beta)
        x_next[..., 5] = omega + h * beta
        # derivatives of the velocity stages with respect to (θ, ω, u_F, u_τ): z (4, ..., 2, 4)
        g = force[..., None] * normal  # g_i
        z = g[..., None] * self._coef.reshape((4,) + (1,) * (g.ndim - 1) + (4,))
        z[..., 2] = heading / m
        for i in (1, 2, 3):
            z[i] += self._damping[i] * z[i - 1]
        rows = (self._weights @ z.reshape(4, -1)).reshape((2,) + z.shape[1:])  # (2, ..., 2, 4)
        a = np.empty(batch + (6, 6))
        a[...] = self._a_const
        a[..., 0:2, 4:6] = rows[1, ..., 0:2]
        a[..., 2:4, 4:6] = rows[0, ..., 0:2]
        b = np.zeros(batch + (6, 2))
        b[..., 0:2, :] = rows[1, ..., 2:4]
        b[..., 2:4, :] = rows[0, ..., 2:4]
        b[..., 4, 1] = self._b_theta
        b[..., 5, 1] = self._b_omega
        return x_next, a, b, heading[0]


def state_from_pose(x: float, y: float, theta: float, speed: float = 0.0) -> np.ndarray:
    """The state of a vehicle at (x, y) [m] heading θ [rad] moving at speed [m/s] along it, not turning."""
    return np.array([x, y, speed * np.cos(theta), speed * np.sin(theta), theta, 0.0])
