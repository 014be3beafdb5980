"""The paper's PID-CBF baseline (section PID-CBF): PI on force, PD on torque, then the CBF safety filter.

    p_θ = [cos θ_ref, sin θ_ref],  p_diff = p − p_ref
    e_F = K_s (s_ref − ‖v‖) + K_a (p_diff · p_θ),          u_F = K_pF e_F + K_iF ∫ e_F dt
    e_T = K_al wrap(θ_ref − θ) − K_t (−p_diff × p_θ),       u_τ = K_pT e_T + K_dT de_T/dt

as printed in the paper (note: with p_diff = p − p_ref, its K_a term adds force when the vehicle
is ahead of the reference; K_a = 0.001 keeps that small). × is the 2-D cross product
a_x b_y − a_y b_x. de_T/dt is the backward difference over dt (0 at the first step). The integral
has no anti-windup (the paper gives none). u_PID then goes through taxitest.control.cbf_filter.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from taxitest.control.barrier_set import make_barriers
from taxitest.control.cbf_filter import CbfFilter
from taxitest.dynamics import ModelParams
from taxitest.frames import wrap_angle
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle


@dataclass(frozen=True)
class PidGains:
    """The paper's gains (Parameterization section); the authors' code uses the same."""

    k_s: float = 1.0
    k_a: float = 0.001
    k_pf: float = 1.0
    k_if: float = 0.5
    k_al: float = 1.0
    k_t: float = 0.01
    k_pt: float = 0.001
    k_dt: float = 0.22


class PidTracker:
    """The nominal PI/PD tracker alone: nominal(t, x) -> u_PID; keeps the integral and last e_T."""

    def __init__(self, reference: Reference, gains: PidGains, dt: float):
        self.reference = reference
        self.gains = gains
        self.dt = float(dt)
        self._integral = 0.0
        self._last_e_t: float | None = None

    def nominal(self, t: float, x) -> np.ndarray:
        g = self.gains
        x = np.asarray(x, dtype=float)
        ref = self.reference.sample(t)
        theta_ref = float(ref.theta)
        p_theta = np.array([np.cos(theta_ref), np.sin(theta_ref)])
        p_diff = x[0:2] - np.asarray(ref.p)
        e_f = g.k_s * (float(ref.speed) - float(np.hypot(x[2], x[3]))) + g.k_a * float(p_diff @ p_theta)
        self._integral += e_f * self.dt
        u_force = g.k_pf * e_f + g.k_if * self._integral
        cross = p_diff[0] * p_theta[1] - p_diff[1] * p_theta[0]
        e_t = g.k_al * float(wrap_angle(theta_ref - x[4])) - g.k_t * (-cross)
        e_t_rate = 0.0 if self._last_e_t is None else (e_t - self._last_e_t) / self.dt
        self._last_e_t = e_t
        return np.array([u_force, g.k_pt * e_t + g.k_dt * e_t_rate])


class PidCbf:
    """PID-CBF controller: make_step(t, x) -> (certified u, ControlInfo with the filter's correction).

    model: bounds and the model the HOCBF conditions use; reference, obstacles as for MpcCbf;
    w [m], alpha_ref, alpha_obs (α0, α1) [1/s] (paper: 10; the authors' code used 1 for PID);
    reference_cbf: filter with the corridor barrier too.
    """

    def __init__(
        self,
        model: ModelParams,
        reference: Reference,
        obstacles: Sequence[Obstacle] = (),
        *,
        dt: float = 0.1,
        gains: PidGains = PidGains(),
        w: float = 8.0,
        alpha_ref: tuple[float, float] = (10.0, 10.0),
        alpha_obs: tuple[float, float] = (10.0, 10.0),
        reference_cbf: bool = True,
    ):
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt = float(dt)
        self.model = model
        self.tracker = PidTracker(reference, gains, dt)
        barriers = make_barriers(
            reference, obstacles, w=w, alpha_ref=alpha_ref, alpha_obs=alpha_obs, reference_cbf=reference_cbf
        )
        self.filter = CbfFilter(model, barriers)

    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        u_nominal = self.tracker.nominal(t, x)
        u, info = self.filter.certify(x, u_nominal, t)
        info.solve_ms = 1e3 * (time.perf_counter() - start)
        return u, info
