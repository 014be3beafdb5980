"""The others as moving obstacles: predictions of where another vehicle will be over a controller's horizon.

A controller's barriers ask an obstacle for position(t), velocity_at(t) and acceleration_at(t) (like
taxitest.obstacles.Obstacle); a MovingObstacle answers from the latest plan in its feed, which the loop
replaces as news arrives (one feed per vehicle, shared by everyone who watches it):

- a broadcast plan (cooperative = true, like an intent message): the other's planned positions and
  velocities at times t_k, interpolated by cubic Hermite pieces (position and velocity match at every
  sample; acceleration is piecewise linear), held at constant velocity past the plan's end;
- constant velocity (not cooperative): the other's last state p + v (t − t0);
- standing still (a parked aircraft, one that has reached its goal, a vehicle at the end of its path).

What a controller knows of the others is their true state (as from ADS-B): the predictions, not the
measurements, are what can be wrong. The separation is always judged on the plant states.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Plan:
    """Planned positions [m] (n, 2) and velocities [m/s] (n, 2) at times t [s] (n,), increasing."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray

    @staticmethod
    def standing(t0: float, p) -> "Plan":
        p = np.asarray(p, dtype=float).reshape(1, 2)
        return Plan(np.array([float(t0)]), p, np.zeros((1, 2)))

    @staticmethod
    def constant_velocity(t0: float, p, v) -> "Plan":
        return Plan(np.array([float(t0)]), np.asarray(p, dtype=float).reshape(1, 2),
                    np.asarray(v, dtype=float).reshape(1, 2))

    @staticmethod
    def from_states(t, states) -> "Plan":
        """From unicycle states x = [p, v, θ, ω] (n, 6) at times t (e.g. an MPC's prediction)."""
        states = np.asarray(states, dtype=float)
        return Plan(np.asarray(t, dtype=float), states[:, 0:2].copy(), states[:, 2:4].copy())


class PlanFeed:
    """The latest plan of one vehicle, as broadcast to (or observed by) everyone else; the loop updates it."""

    def __init__(self, plan: Plan):
        self.plan = plan

    def update(self, plan: Plan) -> None:
        self.plan = plan


@dataclass(frozen=True)
class MovingObstacle:
    """Another vehicle as an obstacle: its motion is the feed's current plan.

    name: for logs and barriers; safe_distance Δ [m] the controller keeps from it (a copy made by
    dataclasses.replace with another Δ shares the feed)."""

    name: str
    safe_distance: float
    feed: PlanFeed
    _cache: list = field(default_factory=lambda: [None, None, None], compare=False, repr=False)

    def _evaluate(self, t):
        t = np.asarray(t, dtype=float)
        plan = self.feed.plan
        tk, pk, vk = plan.t, plan.p, plan.v
        if len(tk) == 1:
            dt = (t - tk[0])[..., None]
            return pk[0] + vk[0] * dt, np.broadcast_to(vk[0], dt.shape[:-1] + (2,)).copy(), np.zeros(t.shape + (2,))
        k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
        h = (tk[k + 1] - tk[k])[..., None]
        s = np.clip((t - tk[k])[..., None] / h, 0.0, 1.0)
        p0, p1, v0, v1 = pk[k], pk[k + 1], vk[k] * h, vk[k + 1] * h
        s2, s3 = s * s, s * s * s
        pos = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * v1
        vel = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * v0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * v1) / h
        acc = ((12 * s - 6) * p0 + (6 * s - 4) * v0 + (-12 * s + 6) * p1 + (6 * s - 2) * v1) / (h * h)
        before = (t < tk[0])[..., None]
        after = (t > tk[-1])[..., None]
        pos = np.where(before, pk[0] + vk[0] * (t[..., None] - tk[0]), pos)
        pos = np.where(after, pk[-1] + vk[-1] * (t[..., None] - tk[-1]), pos)
        vel = np.where(before, vk[0], np.where(after, vk[-1], vel))
        acc = np.where(before | after, 0.0, acc)
        return pos, vel, acc

    def motion(self, t):
        """(position, velocity, acceleration) at t; the last answer is kept, as a barrier asks for all three
        at the same times in a row."""
        t = np.asarray(t, dtype=float)
        plan, key, value = self._cache
        if plan is self.feed.plan and key is not None and key.shape == t.shape and np.array_equal(key, t):
            return value
        value = self._evaluate(t)
        self._cache[:] = [self.feed.plan, t.copy(), value]
        return value

    def position(self, t) -> np.ndarray:
        return self.motion(t)[0].copy()

    def velocity_at(self, t) -> np.ndarray:
        return self.motion(t)[1].copy()

    def acceleration_at(self, t) -> np.ndarray:
        return self.motion(t)[2].copy()
