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

import dataclasses
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from taxitest.control.barrier_set import make_barriers
from taxitest.control.cbf_filter import CbfFilter
from taxitest.control.options import BarrierOptions, ControllerCommon
from taxitest.dynamics import ModelParams
from taxitest.frames import wrap_angle
from taxitest.interfaces import ControlInfo, Reference
from taxitest.obstacles import Obstacle
from taxitest.options import option
from taxitest.registry import ControllerType


def _gain(default: float, doc: str):
    return option(default, low=0.0, high=1e6, doc=doc)


@dataclass(frozen=True)
class PidGains:
    """The paper's gains (Parameterization section); the authors' code uses the same. [controller.pid]"""

    k_s: float = _gain(1.0, "K_s, speed error -> e_F")
    k_a: float = _gain(0.001, "K_a, along-track error -> e_F")
    k_pf: float = _gain(1.0, "K_pF, proportional on e_F")
    k_if: float = _gain(0.5, "K_iF, integral on e_F")
    k_al: float = _gain(1.0, "K_al, heading error -> e_T")
    k_t: float = _gain(0.01, "K_t, cross-track error -> e_T")
    k_pt: float = _gain(0.001, "K_pT, proportional on e_T")
    k_dt: float = _gain(0.22, "K_dT, derivative on e_T")


@dataclass(frozen=True)
class PidCbfOptions(BarrierOptions):
    """The [controller] keys of type = "pid_cbf" (besides taxitest.control.options.ControllerCommon's)."""

    pid: PidGains = option(PidGains(), doc="the tracker's gains")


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

    model: bounds and the model the HOCBF conditions use; reference, obstacles as for MpcCbf; w [m];
    options: PidCbfOptions (the gains, alpha_ref and alpha_obs (α0, α1) [1/s] (paper: 10; the authors' code
    used 1 for PID), reference_cbf: filter with the corridor barrier too); keyword changes replace single
    options (PidCbf(model, ref, reference_cbf=False)).
    """

    def __init__(
        self,
        model: ModelParams,
        reference: Reference,
        obstacles: Sequence[Obstacle] = (),
        *,
        dt: float = 1.0 / ControllerCommon.rate_hz,
        w: float = ControllerCommon.w,
        options: PidCbfOptions | None = None,
        **changes,
    ):
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        o = dataclasses.replace(options or PidCbfOptions(), **changes)
        self.options = o
        self.dt = float(dt)
        self.model = model
        self.tracker = PidTracker(reference, o.pid, dt)
        barriers = make_barriers(
            reference, obstacles, w=w, alpha_ref=o.alpha_ref, alpha_obs=o.alpha_obs, reference_cbf=o.reference_cbf
        )
        self.filter = CbfFilter(model, barriers)

    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        start = time.perf_counter()
        u_nominal = self.tracker.nominal(t, x)
        u, info = self.filter.certify(x, u_nominal, t)
        info.solve_ms = 1e3 * (time.perf_counter() - start)
        return u, info


def build(context, options: PidCbfOptions) -> PidCbf:
    return PidCbf(context.model, context.reference, context.obstacles, dt=context.dt, w=context.w, options=options)


CONTROLLER = ControllerType("pid_cbf", PidCbfOptions, build)
