"""The safety conditions evaluated on the PLANT's states (not the controller's predictions).

h_ref = ½(w² − ‖p − p_ref(t)‖²) and h_o = ½(‖p − p_o(t)‖² − Δ_o²): the run is safe while both are ≥ 0.
A position or barrier value that is not finite (NaN, ±inf) proves nothing, so it counts as a violation;
"no obstacles" is a fact of the scenario (h_obs is None), never read from a missing value.

In a run (judge(..., trajectory=True), as the runner calls it) h_obs is judged over each plant step,
not only at its states: an obstacle moves on a straight line and
the aircraft nearly so within a step, so their relative position runs straight from one state to the
next and its closest approach on that segment is the step's distance. (A fast obstacle and a slow plant
rate otherwise pass straight through the aircraft between two states that are both far away.) h_ref
needs no such care: with both positions moving straight, ‖p − p_ref‖² is convex along the step, so its
largest value is at a state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from taxitest.interfaces import Reference
from taxitest.obstacles import Obstacle


@dataclass(frozen=True)
class Judgement:
    """Safety at k plant states."""

    h_ref: np.ndarray  # (k,) [m²]
    # (k,) the smallest over the obstacles [m²] at each state and on the way to the next one (when known);
    # None: the scenario has no obstacles
    h_obs: np.ndarray | None
    ref: object  # the reference sampled at the k times (taxitest.reference.ReferenceSample)
    unsafe: np.ndarray  # (k,) bool: a condition violated, or a position or barrier value not finite
    finite: bool  # every position and barrier value is finite
    margin: np.ndarray | None = None  # (k,) [m] SafetyMonitor.robustness at the same states, when asked for

    @property
    def h_ref_min(self) -> float:
        """The smallest h_ref [m²]; NaN when any value is NaN."""
        return float(np.min(self.h_ref))

    @property
    def h_obs_min(self) -> float | None:
        """The smallest h_obs [m²]; NaN when any value is NaN; None without obstacles."""
        return None if self.h_obs is None else float(np.min(self.h_obs))


@dataclass(frozen=True)
class SafetyMonitor:
    reference: Reference
    obstacles: Sequence[Obstacle]
    w: float  # corridor half-width [m]

    def judge(self, t, p, *, trajectory: bool = False, after=None, margin: bool = False) -> Judgement:
        """Safety at times t [s] (k,) and positions p [m] (k, 2). trajectory: they are consecutive plant states
        of one run, and each is judged with the plant step that follows it: to the next state, and from the
        last one to `after` = (t [s], p [m]) when given (the first state of the next batch, judged there).
        margin: also give robustness() at these states (Judgement.margin) from the same closest approaches."""
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        ref = self.reference.sample(t)
        h_ref = 0.5 * (self.w**2 - np.sum((p - ref.p) ** 2, axis=-1))
        h_obs = None
        closests = [self._closest(ob, t, p, trajectory, after) for ob in self.obstacles]
        for ob, closest in zip(self.obstacles, closests):
            h = 0.5 * (closest - ob.safe_distance**2)
            h_obs = h if h_obs is None else np.minimum(h_obs, h)  # NaN propagates: a NaN is never hidden
        finite_rows = np.isfinite(h_ref) & np.all(np.isfinite(p), axis=-1)
        if h_obs is not None:
            finite_rows &= np.isfinite(h_obs)
        safe = finite_rows & (h_ref >= 0)
        if h_obs is not None:
            safe &= h_obs >= 0
        margins = self._margin(p, ref.p, closests) if margin else None
        return Judgement(h_ref, h_obs, ref, ~safe, bool(np.all(finite_rows)), margins)

    def evaluate(self, t, p):
        """At times t [s] (k,) and positions p [m] (k, 2): h_ref [m²], the smallest h_obs [m²] (+inf
        without obstacles), each of shape (k,), and the reference sampled at t. Judge with judge()."""
        j = self.judge(t, p)
        h_obs = np.full(j.h_ref.shape, np.inf) if j.h_obs is None else j.h_obs
        return j.h_ref, h_obs, j.ref

    def robustness(self, t, p, p_ref, *, trajectory: bool = False, after=None):
        """The safety margin in metres at times t [s], positions p [m] (k, 2) and reference positions
        p_ref [m] (k, 2): min(w − ‖p − p_ref‖, min_i ‖p − o_i(t)‖ − Δ_i), shape (k,); with trajectory, each
        obstacle's distance is the closest over the plant step that follows (as in judge()); negative is a
        violation, and a value that is not a number counts as one (−inf)."""
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        return self._margin(p, p_ref, [self._closest(ob, t, p, trajectory, after) for ob in self.obstacles])

    @staticmethod
    def _closest(ob: Obstacle, t: np.ndarray, p: np.ndarray, trajectory: bool, after) -> np.ndarray:
        """‖p − p_o‖² [m²] (k,): at each state, or with trajectory the smallest over the step that follows."""
        return _closest_over_steps(ob, t, p, after) if trajectory else np.sum((p - ob.position(t)) ** 2, -1)

    def _margin(self, p: np.ndarray, p_ref, closests: list[np.ndarray]) -> np.ndarray:
        margin = self.w - np.linalg.norm(p - np.asarray(p_ref, dtype=float), axis=-1)
        for ob, closest in zip(self.obstacles, closests):
            margin = np.minimum(margin, np.sqrt(closest) - ob.safe_distance)
        return np.where(np.isnan(margin), -np.inf, margin)


def _closest_over_steps(ob: Obstacle, t: np.ndarray, p: np.ndarray, after) -> np.ndarray:
    """‖p − p_o‖² [m²] (k,) at each state, or the smallest on the step to the next state (to `after` = (t, p)
    for the last one when given): the relative position runs straight between two states."""
    k = len(t)
    if after is not None:  # the states and the next batch's first one: the obstacle's positions in one call
        t = np.append(t, after[0])
        p = np.vstack([p, np.asarray(after[1], dtype=float)[None, :2]])
    r = p - ob.position(t)
    closest = np.sum(r[:k] ** 2, axis=-1)
    n = len(t) - 1
    if n:
        closest[:n] = _closest_approach_sq(r[:n], r[1:])
    return closest


def _closest_approach_sq(r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """The smallest ‖r‖² [m²] on each straight segment from r0 to r1 (n, 2); NaN when an end is not finite."""
    d = r1 - r0
    dd = np.sum(d**2, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.clip(np.where(dd > 0, -np.sum(r0 * d, axis=-1) / dd, 0.0), 0.0, 1.0)
    closest = np.sum((r0 + s[:, None] * d) ** 2, axis=-1)
    bad = ~(np.all(np.isfinite(r0), axis=-1) & np.all(np.isfinite(r1), axis=-1))
    return np.where(bad, np.nan, closest)
