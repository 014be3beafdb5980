"""Control barrier functions of the paper, with the corrected derivatives (DESIGN.md "Barrier functions, corrected").

Both barriers are discs about a moving centre c(t) with r = p − c(t), q = v − ċ(t):

    obstacle (keep out, σ = +1, ρ = Δ):   h_o = ½(‖r‖² − Δ²)
    reference (keep in, σ = −1, ρ = w):   h_r = ½(w² − ‖r‖²)

so with h = σ ½(‖r‖² − ρ²):  ḣ = σ rᵀq,  ḧ = σ(‖q‖² + rᵀ(v̇ − c̈)), v̇ = −(f0/m) v + (u_F/m) e(θ) + d/m
(taxitest.dynamics.acceleration).
For the obstacle this is ḣ_o = (p − p_o)ᵀ(v − v_o), ḧ_o = ‖v − v_o‖² + (p − p_o)ᵀ(v̇ − a_o); for the
reference ḣ_r = (p − p_ref)ᵀ(v_ref − v), ḧ_r = (p − p_ref)ᵀ(a_ref − v̇) − ‖v_ref − v‖².

HOCBF: ψ0 = h, ψ1 = ḣ + α0 h, condition ψ̇1 + α1 ψ1 = ḧ + (α0 + α1) ḣ + α0 α1 h ≥ 0, which is affine in u
and free of u_τ: a·u + b ≥ 0 with a = [σ rᵀe(θ)/m, 0]. The disturbance d defaults to 0: the controller
does not know it. All functions take x (..., 6), u (..., 2) and t (...) and broadcast.

condition_terms and h_terms are the written form (arithmetic only, v̇ from taxitest.dynamics.vector_field)
that condition_value and h evaluate on numpy and the nonlinear MPC traces with CasADi; condition and
condition_gradients are its affine form and exact derivative for the convex MPC, checked against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from taxitest.dynamics import ModelParams, acceleration, heading_vector, vector_field
from taxitest.interfaces import Reference
from taxitest.obstacles import Obstacle

CenterFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
_NORMAL_SIGN = np.array([-1.0, 1.0])  # (cos θ, sin θ) reversed times this = e⊥(θ) = (−sin θ, cos θ)


def _dot(a, b):
    return np.sum(a * b, axis=-1)


@dataclass(frozen=True)
class DiscBarrier:
    """h = σ ½(‖p − c(t)‖² − ρ²) with its HOCBF gains.

    name: for logs; sign σ: +1 keeps the vehicle out of the disc, −1 keeps it in; radius ρ [m];
    alpha0, alpha1 [1/s]: class-K gains of ψ1 = ḣ + α0 h and ψ̇1 + α1 ψ1 ≥ 0; center(t) returns
    the centre's position [m], velocity [m/s] and acceleration [m/s²], each (..., 2); motion, when the
    centre moves at constant velocity (an obstacle), is (p0, v) of that centre = p0 + t v, for BarrierStack.
    """

    name: str
    sign: float
    radius: float
    alpha0: float
    alpha1: float
    center: CenterFn
    motion: tuple[tuple[float, float], tuple[float, float]] | None = None  # centre p0 + t v: (p0 [m], v [m/s])

    def _relative(self, x, t):
        x = np.asarray(x, dtype=float)
        c, c_dot, c_ddot = self.center(np.asarray(t, dtype=float))
        return x[..., 0:2] - c, x[..., 2:4] - c_dot, c_ddot

    def h(self, x, t):
        """h(x, t) [m²]."""
        center = self.center(np.asarray(t, dtype=float))
        return self.h_terms(_components(x), tuple(_components(c) for c in center))

    def h_terms(self, x, center):
        """h from components: x indexed by component (x[0] is p_x), center = (c, ċ, c̈) likewise; arithmetic
        only, so x may be a CasADi symbol."""
        r0, r1 = x[0] - center[0][0], x[1] - center[0][1]
        return self.sign * 0.5 * (r0 * r0 + r1 * r1 - self.radius**2)

    def condition_terms(self, x, u, center, params: ModelParams, d=(0.0, 0.0), *, cos=math.cos, sin=math.sin):
        """ψ̇1 + α1 ψ1 = ḧ + (α0 + α1) ḣ + α0 α1 h from components (as in h_terms; u and d likewise), with v̇
        from taxitest.dynamics.vector_field; cos, sin: the functions matching the components' kind."""
        c, c_dot, c_ddot = center
        f = vector_field(x, u, params, d, cos=cos, sin=sin)
        r0, r1 = x[0] - c[0], x[1] - c[1]
        q0, q1 = x[2] - c_dot[0], x[3] - c_dot[1]
        a0, a1 = f[2] - c_ddot[0], f[3] - c_ddot[1]
        h = self.sign * 0.5 * (r0 * r0 + r1 * r1 - self.radius**2)
        h_dot = self.sign * (r0 * q0 + r1 * q1)
        h_ddot = self.sign * (q0 * q0 + q1 * q1 + r0 * a0 + r1 * a1)
        return h_ddot + (self.alpha0 + self.alpha1) * h_dot + self.alpha0 * self.alpha1 * h

    def h_dot(self, x, t):
        """ḣ [m²/s]."""
        r, q, _ = self._relative(x, t)
        return self.sign * _dot(r, q)

    def h_ddot(self, x, u, t, params: ModelParams, d=(0.0, 0.0)):
        """ḧ [m²/s²] under the model with input u and disturbance force d [N]."""
        x = np.asarray(x, dtype=float)
        r, q, c_ddot = self._relative(x, t)
        accel = acceleration(x[..., 2:4], heading_vector(x[..., 4]), np.asarray(u, dtype=float)[..., 0:1], params,
                             np.asarray(d, dtype=float))
        return self.sign * (_dot(q, q) + _dot(r, accel - c_ddot))

    def psi1(self, x, t):
        """ψ1 = ḣ + α0 h [m²/s]."""
        return self.h_dot(x, t) + self.alpha0 * self.h(x, t)

    def condition(self, x, t, params: ModelParams, d=(0.0, 0.0)):
        """(a (..., 2), b (...)) with ψ̇1 + α1 ψ1 = a·u + b; a[..., 1] = 0 (no u_τ)."""
        x = np.asarray(x, dtype=float)
        r, q, c_ddot = self._relative(x, t)
        e = heading_vector(x[..., 4])
        drift = acceleration(x[..., 2:4], e, 0.0, params, np.asarray(d, dtype=float)) - c_ddot  # v̇ − c̈ at u_F = 0
        h = self.sign * 0.5 * (_dot(r, r) - self.radius**2)
        h_dot = self.sign * _dot(r, q)
        b = self.sign * (_dot(q, q) + _dot(r, drift)) + (self.alpha0 + self.alpha1) * h_dot
        b = b + self.alpha0 * self.alpha1 * h
        a_force = self.sign * _dot(r, e) / params.mass  # ∂v̇/∂u_F = e/m
        a = np.stack([a_force, np.zeros_like(a_force)], axis=-1)
        return a, b

    def condition_value(self, x, u, t, params: ModelParams, d=(0.0, 0.0)):
        """ψ̇1 + α1 ψ1 at (x, u): must be ≥ 0 (condition_terms on numpy)."""
        center = tuple(_components(c) for c in self.center(np.asarray(t, dtype=float)))
        return self.condition_terms(_components(x), _components(u), center, params, _components(d),
                                    cos=np.cos, sin=np.sin)

    def condition_gradients(self, x, u, t, params: ModelParams, d=(0.0, 0.0), center=None):
        """(value, ∂/∂x (..., 6), ∂/∂u (..., 2)) of the condition, for linearising it in the MPC.

        center: the centre's (position, velocity, acceleration) at t when the caller has it already
        (the MPC samples the reference once per step), else center(t) is evaluated.
        """
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        center = self.center(np.asarray(t, dtype=float)) if center is None else center
        s, a01, a_sum = self.sign, self.alpha0 * self.alpha1, self.alpha0 + self.alpha1
        return _condition_gradients((s, self.radius**2, a_sum, a01 * 0.5), (s, a_sum, a01), x, u, center, params, d)

    def h_gradient(self, x, t):
        """(h, ∂h/∂x (..., 6)), for the discrete-time CBF h(x_{k+1}) ≥ (1 − γ) h(x_k)."""
        x = np.asarray(x, dtype=float)
        r, _, _ = self._relative(x, t)
        grad = np.zeros(x.shape[:-1] + (6,))
        grad[..., 0:2] = self.sign * r
        return self.sign * 0.5 * (_dot(r, r) - self.radius**2), grad


def _components(a):
    """A numpy array with its last (component) axis first, as condition_terms and h_terms index it."""
    return np.moveaxis(np.asarray(a, dtype=float), -1, 0)


def _condition_gradients(gains, gains_2d, x, u, center, params: ModelParams, d, heading=None):
    """DiscBarrier.condition_gradients written once for one barrier (gains plain floats) or several at once
    (BarrierStack: gains (B, 1) arrays, gains_2d (B, 1, 1), centers (B, N, 2)). gains = (σ, ρ², α0 + α1,
    ½ α0 α1); gains_2d = (σ, α0 + α1, α0 α1) shaped for the (…, 2) terms; heading: e(θ) of x when known.
    e(θ), e⊥(θ) and v̇ are computed on x's own shape and broadcast over the barriers (the same floats)."""
    s, radius2, a_sum, a01_half = gains
    s2, a_sum2, a01_2 = gains_2d
    c, c_dot, c_ddot = center
    r = x[..., 0:2] - c
    q = x[..., 2:4] - c_dot
    m, k = params.mass, params.friction / params.mass
    force = u[..., 0] / m
    # rows: q, relative acceleration v̇ − c̈, r, e(θ), e⊥(θ); their dot products with r in one matmul
    batch = r.shape[:-1]  # r holds x and the centres broadcast; u (..., 2) broadcasts against it, or widens it
    if batch[len(batch) - u.ndim + 1:] != u.shape[:-1]:
        batch = np.broadcast_shapes(batch, u.shape[:-1])
    if heading is None:
        theta = x[..., 4]
        heading = np.empty(theta.shape + (2,))
        heading[..., 0] = np.cos(theta)
        heading[..., 1] = np.sin(theta)
    rows = np.empty(batch + (5, 2))
    rows[..., 0, :] = q
    rows[..., 3, :] = heading
    rows[..., 4, :] = heading[..., ::-1] * _NORMAL_SIGN
    v_dot = acceleration(x[..., 2:4], heading, u[..., 0:1], params, np.asarray(d, dtype=float))
    np.subtract(v_dot, c_ddot, out=rows[..., 1, :])
    rows[..., 2, :] = r
    r_dot = (rows @ r[..., :, None])[..., 0]  # r·q, r·(v̇ − c̈), r·r, r·e, r·e⊥
    q_q = q[..., 0] * q[..., 0] + q[..., 1] * q[..., 1]
    value = s * (q_q + r_dot[..., 1] + a_sum * r_dot[..., 0] + a01_half * (r_dot[..., 2] - radius2))
    grad = np.zeros(value.shape + (6,))
    grad[..., 0:2] = s2 * (rows[..., 1, :] + a_sum2 * q + a01_2 * r)
    grad[..., 2:4] = s2 * (2.0 * q + (a_sum2 - k) * r)
    grad[..., 4] = (s * force) * r_dot[..., 4]
    grad_u = np.zeros(value.shape + (2,))
    grad_u[..., 0] = (s / m) * r_dot[..., 3]
    return value, grad, grad_u


class BarrierStack:
    """Several disc barriers evaluated together over a horizon: (B, N) arrays in one pass, each row the same
    floats as its barrier's own condition_gradients / h_gradient. A barrier whose centre moves at constant
    velocity (DiscBarrier.motion: an obstacle) has its centre computed here for all such barriers at once."""

    def __init__(self, barriers):
        self.barriers = list(barriers)

        def column(values):
            return np.array(values, dtype=float).reshape(-1, 1)

        b = self.barriers
        a01 = column([x.alpha0 * x.alpha1 for x in b])
        self._gains = (column([x.sign for x in b]), column([x.radius**2 for x in b]),
                       column([x.alpha0 + x.alpha1 for x in b]), a01 * 0.5)
        self._gains_2d = (self._gains[0][:, :, None], self._gains[2][:, :, None], a01[:, :, None])
        self._moving = [j for j, x in enumerate(b) if x.motion is not None]
        self._others = [j for j, x in enumerate(b) if x.motion is None]
        self._p0 = np.array([b[j].motion[0] for j in self._moving], dtype=float).reshape(-1, 1, 2)
        self._v = np.array([b[j].motion[1] for j in self._moving], dtype=float).reshape(-1, 1, 2)
        self._run = (self._moving[0], self._moving[-1] + 1) if self._moving else None
        if self._run and self._run[1] - self._run[0] != len(self._moving):
            self._run = None  # not one block: fill one by one

    def __len__(self) -> int:
        return len(self.barriers)

    def centers(self, t, known=None):
        """(c, ċ, c̈) of every barrier at times t (N,): three (B, N, 2) arrays. known: {index: (c, ċ, c̈)} of
        barriers whose centre the caller has already sampled at t (the MPC's reference)."""
        t = np.asarray(t, dtype=float)
        known = known or {}
        shape = (len(self.barriers),) + t.shape + (2,)
        out = (np.empty(shape), np.empty(shape), np.zeros(shape))
        if self._moving:
            pos = self._p0 + np.multiply.outer(t, self._v[:, 0, :]).transpose(1, 0, 2)  # p0 + t v, as Obstacle
            if self._run is not None:
                lo, hi = self._run
                out[0][lo:hi] = pos
                out[1][lo:hi] = self._v
            else:
                for i, j in enumerate(self._moving):
                    out[0][j] = pos[i]
                    out[1][j] = self._v[i]
        for j in self._others:
            value = known[j] if j in known else self.barriers[j].center(t)
            for arr, part in zip(out, value):
                arr[j] = part
        return out

    def condition_gradients(self, x, u, centers, params: ModelParams, d=(0.0, 0.0), heading=None):
        """(value (B, N), ∂/∂x (B, N, 6), ∂/∂u (B, N, 2)) at x (N, 6), u (N, 2) with centers from centers();
        heading: e(θ) of x (N, 2) when the caller has it."""
        return _condition_gradients(self._gains, self._gains_2d, np.asarray(x, dtype=float),
                                    np.asarray(u, dtype=float), centers, params, d, heading)

    def h_gradient(self, x, centers):
        """(h (B, N), ∂h/∂x (B, N, 6)) at x (N, 6) with centers from centers()."""
        x = np.asarray(x, dtype=float)
        s, radius2 = self._gains[0], self._gains[1]
        r = x[..., 0:2] - centers[0]
        grad = np.zeros(r.shape[:-1] + (6,))
        grad[..., 0:2] = self._gains_2d[0] * r
        return s * 0.5 * (_dot(r, r) - radius2), grad


def obstacle_barrier(obstacle, alpha0: float = 10.0, alpha1: float = 10.0) -> DiscBarrier:
    """Keep at least obstacle.safe_distance Δ [m] from a taxitest.obstacles.Obstacle (static or moving)."""

    def center(t):
        return obstacle.position(t), obstacle.velocity_at(t), obstacle.acceleration_at(t)

    # a plain Obstacle moves on a straight line (BarrierStack computes such centres at once); anything else
    # (a subclass, traffic's predicted aircraft) moves as its own position() says
    straight = type(obstacle) is Obstacle
    motion = (tuple(obstacle.p0), tuple(obstacle.velocity)) if straight else None
    return DiscBarrier(obstacle.name, 1.0, float(obstacle.safe_distance), alpha0, alpha1, center, motion=motion)


def reference_barrier(reference: Reference, width: float = 8.0, alpha0: float = 10.0,
                      alpha1: float = 10.0) -> DiscBarrier:
    """Stay within width w [m] of the time-stamped reference point p_ref(t)."""

    def center(t):
        sample = reference.sample(t)
        return np.asarray(sample.p), np.asarray(sample.velocity), np.asarray(sample.acceleration)

    return DiscBarrier("reference", -1.0, float(width), alpha0, alpha1, center)
