"""A reference re-timed with holds: the same path, travelled on a warped clock.

A hold stops the reference at a point of its path for a while, then lets it continue: the reference
decelerates to that point, stands still, and accelerates back onto its original speed profile. A delayed
start (traffic's start_time) is a hold at the start without the deceleration. The geometry is untouched;
only time is warped, τ = τ(t) with τ' ∈ [0, 1], so that

    p(t) = P(τ),   ṗ = P'(τ) τ',   p̈ = P''(τ) τ'² + P'(τ) τ''

where P is the original reference. τ is piecewise quadratic in t: τ' ramps linearly from 1 to 0 over
ramp = v / decel seconds before a hold (v: the original speed there) and from 0 to 1 after it, so the
reference brakes and pulls away at about decel [m/s²] on a constant-speed profile. Everything is in one
clock (the run's simulated time [s]); RetimedReference offers the interface of taxitest.reference.Reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.errors import InputError
from taxitest.reference import ReferenceSample, sample_times

MIN_RAMP_S = 0.5  # [s] the shortest ramp, so that a hold on a slow stretch still brakes smoothly


@dataclass(frozen=True)
class Hold:
    """Stand still at path length s [m] of the reference for duration [s]; s = 0 with no ramp is a late start."""

    s: float
    duration: float
    reason: str = ""


@dataclass(frozen=True)
class _Piece:
    """τ(t) = tau0 + rate0 (t − t0) + ½ curv (t − t0)² on [t0, next piece's t0)."""

    t0: float
    tau0: float
    rate0: float
    curv: float


class TimeWarp:
    """The map t -> τ of a list of holds on a reference (original clock τ, warped clock t)."""

    def __init__(self, reference, holds: list[Hold], decel: float, start_delay: float = 0.0):
        if not (decel > 0 and math.isfinite(decel)):
            raise InputError(f"hold deceleration {decel!r} m/s²; expected a positive number")
        if not (start_delay >= 0 and math.isfinite(start_delay)):
            raise InputError(f"start delay {start_delay!r} s; expected a time ≥ 0")
        self.reference = reference
        self.decel = float(decel)
        self.start_delay = float(start_delay)
        self.holds = sorted(holds, key=lambda h: h.s)
        for h in self.holds:
            if not (math.isfinite(h.duration) and h.duration >= 0 and math.isfinite(h.s)):
                raise InputError(f"hold at s = {h.s!r} m for {h.duration!r} s; expected finite, duration ≥ 0")
        pieces = [_Piece(0.0, 0.0, 0.0, 0.0)] if self.start_delay > 0 else []
        t, tau = self.start_delay, 0.0
        for tau_h, ramp_in, duration, ramp_out in self._hold_times():
            if tau_h - ramp_in / 2 > tau:  # cruise to the start of the braking ramp
                pieces.append(_Piece(t, tau, 1.0, 0.0))
                t, tau = t + (tau_h - ramp_in / 2 - tau), tau_h - ramp_in / 2
            if ramp_in > 0:
                pieces.append(_Piece(t, tau, 1.0, -1.0 / ramp_in))
                t, tau = t + ramp_in, tau + ramp_in / 2
            pieces.append(_Piece(t, tau, 0.0, 0.0))
            t += duration
            if ramp_out > 0:
                pieces.append(_Piece(t, tau, 0.0, 1.0 / ramp_out))
                t, tau = t + ramp_out, tau + ramp_out / 2
        pieces.append(_Piece(t, tau, 1.0, 0.0))
        self._t0 = np.array([p.t0 for p in pieces])
        self._tau0 = np.array([p.tau0 for p in pieces])
        self._rate0 = np.array([p.rate0 for p in pieces])
        self._curv = np.array([p.curv for p in pieces])
        self.duration = t + max(0.0, reference.duration - tau)  # [s] when the warped reference ends

    def _hold_times(self) -> list[tuple[float, float, float, float]]:
        """(τ at the hold point, ramp in, duration, ramp out) per hold [s], ramps shortened where they would
        overlap their neighbours; a hold at the very start has no braking ramp."""
        ref = self.reference
        rows = []
        for h in self.holds:
            tau_h = _time_at_length(ref, h.s)
            speed = float(ref.sample(tau_h).speed) if tau_h < ref.duration else 0.0
            if speed <= 0.0:  # already at rest there (the start of a profile from rest, or the end)
                speed = float(np.max(ref.sample(np.array([max(tau_h - 1.0, 0.0), tau_h + 1.0])).speed))
            ramp = max(speed / self.decel, MIN_RAMP_S)
            ramp_in = 0.0 if tau_h <= 0.0 else ramp
            rows.append([tau_h, ramp_in, h.duration, ramp])
        for k in range(len(rows)):  # braking may not begin before the last pull-away ended, nor before τ = 0
            room_before = rows[k][0] - (rows[k - 1][0] if k else 0.0)
            used = rows[k][1] / 2 + (rows[k - 1][3] / 2 if k else 0.0)
            if used > room_before:
                f = room_before / used if used > 0 else 0.0
                rows[k][1] *= f
                if k:
                    rows[k - 1][3] *= f
        return [tuple(r) for r in rows]

    def __call__(self, t):
        """(τ, τ', τ'') at t [s]; t may be an array."""
        t = np.asarray(t, dtype=float)
        k = np.maximum(np.searchsorted(self._t0, t, side="right") - 1, 0)
        dt = np.maximum(t - self._t0[k], 0.0)
        curv = self._curv[k]
        rate = self._rate0[k] + curv * dt
        tau = self._tau0[k] + self._rate0[k] * dt + 0.5 * curv * dt * dt
        before = t < self._t0[0]
        return np.where(before, 0.0, tau), np.where(before, 0.0, rate), np.where(before, 0.0, curv)


def _time_at_length(reference, s: float) -> float:
    """The first original time τ [s] at which the reference reaches path length s [m] (bisection on s(τ))."""
    s = min(max(float(s), 0.0), reference.length)
    lo, hi = 0.0, reference.duration
    if s <= 0.0:
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(reference.sample(mid).s) < s - 1e-9:
            lo = mid
        else:
            hi = mid
    return hi


class RetimedReference:
    """A reference (taxitest.reference.Reference) on a warped clock: holds, and a late start.

    Offers what the controllers, monitors and plots use of a Reference: sample, samples, project,
    at_length, length, duration, waypoints, turn_radius. holds: Hold list; decel [m/s²]: braking and
    pull-away of the ramps; start_delay [s]: stand at the start until then.
    """

    def __init__(self, base, holds: list[Hold] = (), *, decel: float = 0.5, start_delay: float = 0.0):
        self.base = base
        self.holds = tuple(sorted(holds, key=lambda h: h.s))
        self.decel = float(decel)
        self.start_delay = float(start_delay)
        self.warp = TimeWarp(base, list(self.holds), decel, start_delay)
        self.duration = self.warp.duration
        self.length = base.length
        self.waypoints = base.waypoints
        self.turn_radius = base.turn_radius

    def with_hold(self, hold: Hold) -> "RetimedReference":
        """A copy with one more hold (a hold at the same point lengthens the one there)."""
        holds = list(self.holds)
        for i, h in enumerate(holds):
            if abs(h.s - hold.s) < 1e-6:
                holds[i] = Hold(h.s, h.duration + hold.duration, h.reason or hold.reason)
                break
        else:
            holds.append(hold)
        return RetimedReference(self.base, holds, decel=self.decel, start_delay=self.start_delay)

    def __repr__(self) -> str:
        return (f"RetimedReference({self.base!r}, start_delay={self.start_delay:g} s, "
                f"{len(self.holds)} holds, duration={self.duration:.1f} s)")

    def sample(self, t) -> ReferenceSample:
        t = np.asarray(t, dtype=float)
        tau, rate, curv = self.warp(t)
        b = self.base.sample(tau)
        velocity = b.velocity * rate[..., None]
        acceleration = b.acceleration * (rate * rate)[..., None] + b.velocity * curv[..., None]
        return ReferenceSample(t, b.p, b.theta, velocity, acceleration, b.curvature, b.s, b.speed * rate)

    def samples(self, dt: float) -> ReferenceSample:
        return self.sample(sample_times(self.duration, dt))

    def project(self, point) -> tuple[float, float]:
        return self.base.project(point)

    def project_at(self, t: float, point) -> tuple[float, float]:
        return self.base.project(point)

    def at_length(self, s):
        return self.base.at_length(s)

    def position(self, t) -> np.ndarray:
        """p_ref(t) [m], (..., 2): what the conflict check samples."""
        return np.asarray(self.sample(t).p)
