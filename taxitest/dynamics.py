"""The paper's unicycle model (eq. unicycle_dyn): one definition for the controllers and the unicycle plant.

State x = [p_x, p_y, v_x, v_y, θ, ω] ([m], [m/s], [rad], [rad/s]); input u = [u_F, u_τ] ([N], [N m]).

    ṗ = v
    v̇ = −(f0/m) v + (u_F/m) e(θ) + d/m        e(θ) = [cos θ, sin θ]
    θ̇ = ω
    ω̇ = u_τ / I

d [N] is the disturbance force (crosswind) that the plant applies and the controller does not know.
Every function takes its parameters explicitly and works on one state or on a batch: x (..., 6),
u (..., 2), so a whole MPC horizon is linearised in one call.
"""

from __future__ import annotations

import numpy as np

from taxitest.aircraft import ModelParams

STATE_SIZE = 6
INPUT_SIZE = 2


def heading_vector(theta):
    """e(θ) = [cos θ, sin θ] with shape theta.shape + (2,)."""
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def derivative(x, u, params: ModelParams, d=(0.0, 0.0)):
    """ẋ = f(x, u, d) for x (..., 6), u (..., 2), d (2,) or (..., 2) [N]."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    d = np.asarray(d, dtype=float)
    m = params.mass
    k = params.friction / m
    force = u[..., 0] / m
    theta = x[..., 4]
    if x.ndim >= u.ndim and x.ndim >= d.ndim:
        out = np.empty_like(x)  # the common case; broadcast_shapes costs more than the arithmetic
    else:
        out = np.empty(np.broadcast_shapes(x.shape[:-1], u.shape[:-1], d.shape[:-1]) + (6,))
    out[..., 0:2] = x[..., 2:4]
    out[..., 2] = -k * x[..., 2] + force * np.cos(theta) + d[..., 0] / m
    out[..., 3] = -k * x[..., 3] + force * np.sin(theta) + d[..., 1] / m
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
    k1 = derivative(x, u, params, d)
    k2 = derivative(x + 0.5 * dt * k1, u, params, d)
    k3 = derivative(x + 0.5 * dt * k2, u, params, d)
    k4 = derivative(x + dt * k3, u, params, d)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_step_jacobians(x, u, dt: float, params: ModelParams, d=(0.0, 0.0)):
    """x⁺ = rk4_step(x, u) and its exact Jacobians A = ∂x⁺/∂x (..., 6, 6), B = ∂x⁺/∂u (..., 6, 2).

    The chain rule through the four stages: stage i is evaluated at x_i = x + c_i dt k_{i−1}, so
    ∂k_i/∂x = F_x(x_i) (I + c_i dt ∂k_{i−1}/∂x) and ∂k_i/∂u = F_x(x_i) c_i dt ∂k_{i−1}/∂u + F_u(x_i).
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    x = np.broadcast_to(x, batch + (6,))
    eye = np.broadcast_to(np.eye(6), batch + (6, 6))
    stages, dk_dx, dk_du = [], [], []
    x_stage = x
    for i, c in enumerate((0.0, 0.5, 0.5, 1.0)):
        if i > 0:
            x_stage = x + c * dt * stages[-1]
        k = derivative(x_stage, u, params, d)
        fx, fu = derivative_jacobians(x_stage, u, params)
        if i == 0:
            jx, ju = fx, fu
        else:
            jx = fx @ (eye + c * dt * dk_dx[-1])
            ju = fx @ (c * dt * dk_du[-1]) + fu
        stages.append(k)
        dk_dx.append(jx)
        dk_du.append(ju)
    weights = (1.0, 2.0, 2.0, 1.0)
    x_next = x + (dt / 6.0) * sum(w * k for w, k in zip(weights, stages))
    a = eye + (dt / 6.0) * sum(w * j for w, j in zip(weights, dk_dx))
    b = (dt / 6.0) * sum(w * j for w, j in zip(weights, dk_du))
    return x_next, a, b


def state_from_pose(x: float, y: float, theta: float, speed: float = 0.0) -> np.ndarray:
    """The state of a vehicle at (x, y) [m] heading θ [rad] moving at speed [m/s] along it, not turning."""
    return np.array([x, y, speed * np.cos(theta), speed * np.sin(theta), theta, 0.0])
