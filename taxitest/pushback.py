"""The pushback phase of a run: the tug's path and timeline, and the reference judged throughout.

A route that starts with a pushback (taxitest.routing Manoeuvre "pushback") runs in three phases of
run time t [s]:

    0 <= t < t_tow        "pushback": the tug pushes the aircraft tail first along its path, from rest
                          at the stand to rest at the taxi start (speed <= PUSHBACK_SPEED, changing at
                          most PUSHBACK_ACCEL); brakes released, engines idle.
    t_tow <= t < t_taxi   "hold": the tug has gone; brakes set, engines brought to break-away thrust
                          (the plant's own start hold, 0 s on the unicycle).
    t_taxi <= t           "taxi": the controller tracks the taxi reference, shifted to start at t_taxi.

What the safety monitor judges (p_ref(t) during the pushback): the point of the tug's path at the
path's own time, i.e. the pushback reference sampled at t; during the hold, the taxi start, held still;
afterwards the taxi reference at t − t_taxi. The same h_ref = ½(w² − ‖p − p_ref(t)‖²) and the same
obstacle barriers apply in every phase: a tug that drags the aircraft out of its corridor or into an
obstacle is a violation like any other. PhasedReference.sample gives that p_ref(t); its theta is the
aircraft's reference heading, which during the pushback is opposite to the direction of motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.interfaces import ControlInfo
from taxitest.reference import Reference, ReferenceSample, build_reference

PUSHBACK_SPEED = 1.0  # [m/s] the tug's speed along its path (walking pace, as at airports)
PUSHBACK_ACCEL = 0.1  # [m/s²] how fast the tug's path speed changes (starting and stopping)
PHASES = ("pushback", "hold", "taxi")


@dataclass(frozen=True)
class Pushback:
    """The pushback's path (a Reference in the direction of motion, i.e. backwards) and its timeline."""

    path: Reference
    hold_s: float  # [s] braked at the taxi start before the controller takes over
    start_theta: float  # [rad] aircraft heading at the stand
    end_theta: float  # [rad] aircraft heading when the tug leaves it (along the first taxi leg)

    @property
    def t_tow(self) -> float:
        """End of towing [s]."""
        return self.path.duration

    @property
    def t_taxi(self) -> float:
        """Handover to the controller [s]."""
        return self.path.duration + self.hold_s

    def phase(self, t: float) -> str:
        return "pushback" if t < self.t_tow else "hold" if t < self.t_taxi else "taxi"


def plan_pushback(manoeuvre, hold_s: float, *, speed: float = PUSHBACK_SPEED,
                  accel: float = PUSHBACK_ACCEL) -> Pushback:
    """The Pushback of a route's pushback manoeuvre: its waypoints with fillets of the manoeuvre's
    radius, travelled from rest to rest at speed [m/s], changing speed at accel [m/s²]."""
    path = build_reference(manoeuvre.xy, manoeuvre.turn_radius_m, speed, accel=accel, decel=accel,
                           start_speed=0.0, stop_at_end=True)
    return Pushback(path, float(hold_s), float(manoeuvre.start_theta), float(manoeuvre.end_theta))


class ShiftedReference:
    """A reference that starts at run time t0 [s]: sample(t) is the reference at t − t0 (held at its
    start before t0). What the controller tracks after a pushback."""

    def __init__(self, reference: Reference, t0: float):
        self.reference = reference
        self.t0 = float(t0)
        self.length = reference.length
        self.duration = self.t0 + reference.duration
        self.waypoints = reference.waypoints
        self.turn_radius = reference.turn_radius

    def sample(self, t) -> ReferenceSample:
        t = np.asarray(t, dtype=float)
        s = self.reference.sample(t - self.t0)
        return ReferenceSample(t, s.p, s.theta, s.velocity, s.acceleration, s.curvature, s.s, s.speed)

    def project(self, point) -> tuple[float, float]:
        return self.reference.project(point)

    def project_at(self, t: float, point) -> tuple[float, float]:
        return self.reference.project(point)


class PhasedReference:
    """p_ref(t) over a whole run that starts with a pushback (see the module docstring).

    Offers what the safety monitor, the runner and the plots use: sample(t), project_at(t, p),
    phase(t), length, duration, and parts (each phase's path with its start time)."""

    def __init__(self, pushback: Pushback, taxi: Reference):
        self.pushback = pushback
        self.taxi = taxi
        self.t_tow = pushback.t_tow
        self.t_taxi = pushback.t_taxi
        self.length = pushback.path.length + taxi.length
        self.duration = self.t_taxi + taxi.duration
        self.waypoints = taxi.waypoints
        self.turn_radius = taxi.turn_radius
        self.parts = (("pushback", pushback.path, 0.0), ("taxi", taxi, self.t_taxi))
        # the aircraft's heading is the path's direction + π, shifted by whole turns to meet the taxi
        # reference's heading at the handover (they are one angle: the tug leaves it facing that way)
        end = float(pushback.path.sample(pushback.path.duration).theta) + math.pi
        self._turns = 2 * math.pi * round((float(taxi.sample(0.0).theta) - end) / (2 * math.pi))

    def phase(self, t: float) -> str:
        return self.pushback.phase(t)

    def sample(self, t) -> ReferenceSample:
        """The reference at time(s) t [s]; theta is the aircraft's heading (backwards in the pushback)."""
        t = np.asarray(t, dtype=float)
        towed = self.pushback.path.sample(t)
        taxi = self.taxi.sample(t - self.t_taxi)  # held at the taxi start before t_taxi (the hold)
        on_tug = t < self.t_tow
        pick = on_tug[..., None]
        theta = np.where(on_tug, towed.theta + math.pi + self._turns, taxi.theta)
        return ReferenceSample(
            t, np.where(pick, towed.p, taxi.p), theta, np.where(pick, towed.velocity, taxi.velocity),
            np.where(pick, towed.acceleration, taxi.acceleration), np.where(on_tug, towed.curvature, taxi.curvature),
            np.where(on_tug, towed.s, self.pushback.path.length + taxi.s), np.where(on_tug, towed.speed, taxi.speed),
        )

    def samples(self, dt: float) -> ReferenceSample:
        n = int(math.floor(self.duration / dt + 1e-9))
        return self.sample(np.append(np.arange(n + 1) * dt, self.duration))

    def project(self, point) -> tuple[float, float]:
        """(s, d) on the taxi path (see cross_track for the phase-aware distance)."""
        return self.taxi.project(point)

    def project_at(self, t: float, point) -> tuple[float, float]:
        """(s, d) on the path of the phase at t: s [m] along the run's whole path (the pushback's, then the
        taxi's), d [m] signed cross-track, left of the motion positive."""
        if t < self.t_tow:
            return self.pushback.path.project(point)
        s, d = self.taxi.project(point)
        return self.pushback.path.length + s, d


class HandoverController:
    """The scenario's controller, idle until the tug hands the aircraft over at t_taxi: before then it
    returns u = 0 with the phase as its status (the plant ignores u while towed and holding)."""

    def __init__(self, controller, pushback: Pushback):
        self.controller = controller
        self.pushback = pushback
        self.dt = controller.dt

    def make_step(self, t: float, x) -> tuple[np.ndarray, ControlInfo]:
        phase = self.pushback.phase(t)
        if phase != "taxi":
            return np.zeros(2), ControlInfo(status=phase, solve_ms=math.nan)
        return self.controller.make_step(t, x)
