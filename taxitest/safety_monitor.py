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

import math
from dataclasses import dataclass, field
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
    # (h_ref, h_obs or None, margin or None, unsafe) as lists of Python floats (bools), when judge() made them
    values: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def h_ref_min(self) -> float:
        """The smallest h_ref [m²]; NaN when any value is NaN."""
        if self.finite and self.values is not None:
            return min(self.values[0])  # the same float: no NaN, and no value is −0 (h_ref = ½(w² − e), e ≥ +0)
        return float(self.h_ref.min())

    @property
    def h_obs_min(self) -> float | None:
        """The smallest h_obs [m²]; NaN when any value is NaN; None without obstacles."""
        if self.h_obs is None:
            return None
        if self.finite and self.values is not None:
            return min(self.values[1])  # as h_ref_min: h_obs = ½(c − Δ²) with c ≥ +0 is never −0
        return float(self.h_obs.min())

    @property
    def margin_min(self) -> float:
        """The smallest margin [m] (judge(margin=True)); −inf when a value was not finite."""
        if self.finite and self.values is not None and self.values[2] is not None:
            return min(self.values[2])  # finite, never −0 (w − √e, √c − Δ with Δ ≥ 0)
        return float(self.margin.min()) if self.finite else -math.inf

    @property
    def unsafe_count(self) -> int:
        """How many of the k states are unsafe (or not finite)."""
        return sum(self.values[3]) if self.values is not None else int(np.count_nonzero(self.unsafe))


@dataclass(frozen=True)
class SafetyMonitor:
    reference: Reference
    obstacles: Sequence[Obstacle]
    w: float  # corridor half-width [m]

    def judge(self, t, p, *, trajectory: bool = False, after=None, margin: bool = False) -> Judgement:
        """Safety at times t [s] (k,) and positions p [m] (k, 2) (an array, or a list of (x, y) pairs of Python
        floats, used as they are). trajectory: they are consecutive plant states
        of one run, and each is judged with the plant step that follows it: to the next state, and from the
        last one to `after` = (t [s], p [m]) when given (the first state of the next batch, judged there).
        margin: also give robustness() at these states (Judgement.margin) from the same closest approaches.

        This runs at every control step on a hold's ~10 states: past the reference's sample, the values are
        worked out in plain floats (numpy's per-call cost is far above the arithmetic on arrays this short),
        operation for operation as numpy would (x·x for a square, np.minimum's rule for NaN)."""
        t = np.asarray(t, dtype=float)
        ref = self.reference.sample(t)
        points = p if type(p) is list else np.asarray(p, dtype=float).tolist()  # a list: (x, y) pairs of floats
        errors = _distances_sq(points, ref.p.tolist())
        w2 = self.w**2
        h_ref = [0.5 * (w2 - e) for e in errors]
        closests = self._closest(t, points, trajectory, after)
        h_obs = None
        for ob, closest in zip(self.obstacles, closests):
            safe_sq = ob.safe_distance**2
            h = [0.5 * (c - safe_sq) for c in closest]
            h_obs = h if h_obs is None else list(map(_least, h_obs, h))  # NaN propagates: a NaN is never hidden
        # a position that is not finite makes its h_ref NaN or -inf, so the rows' test covers the positions too
        if h_obs is None:
            finite = [math.isfinite(h) for h in h_ref]
            unsafe = [not (f and h >= 0.0) for f, h in zip(finite, h_ref)]
        else:
            finite = [math.isfinite(h) and math.isfinite(o) for h, o in zip(h_ref, h_obs)]
            unsafe = [not (f and h >= 0.0 and o >= 0.0) for f, h, o in zip(finite, h_ref, h_obs)]
        margins = self._margin(errors, closests) if margin else None
        return Judgement(np.array(h_ref), None if h_obs is None else np.array(h_obs), ref, np.array(unsafe),
                         all(finite), None if margins is None else np.array(margins), (h_ref, h_obs, margins, unsafe))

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
        points = np.asarray(p, dtype=float).tolist()
        errors = _distances_sq(points, np.asarray(p_ref, dtype=float).tolist())
        return np.array(self._margin(errors, self._closest(t, points, trajectory, after)))

    def _closest(self, t: np.ndarray, points: list, trajectory: bool, after) -> list[list[float]]:
        """‖p − p_o‖² [m²] per obstacle, k each: at each state, or with trajectory the smallest over the step that
        follows it (to `after` = (t, p) for the last one when given)."""
        if not self.obstacles:
            return []
        k = len(points)
        if trajectory and after is not None:  # the states and the next batch's first one: each obstacle in one call
            t = np.append(t, float(after[0]))
            points = points + [np.asarray(after[1], dtype=float)[:2].tolist()]
        out = []
        for ob in self.obstacles:
            r = [(x - ox, y - oy) for (x, y), (ox, oy) in zip(points, ob.position(t).tolist())]
            steps = [_closest_approach_sq(r0, r1) for r0, r1 in zip(r, r[1:])] if trajectory else []
            out.append(steps[:k] + [x * x + y * y for x, y in r[len(steps): k]])
        return out

    def _margin(self, errors: list[float], closests: list[list[float]]) -> list[float]:
        """robustness() from ‖p − p_ref‖² and the obstacles' closest ‖p − p_o‖² [m²]."""
        w = self.w
        margin = [w - math.sqrt(e) for e in errors]
        for ob, closest in zip(self.obstacles, closests):
            d = ob.safe_distance
            margin = [_least(m, math.sqrt(c) - d) for m, c in zip(margin, closest)]
        return [-math.inf if m != m else m for m in margin]


def _distances_sq(a: list, b: list) -> list[float]:
    """‖a_j − b_j‖² [m²] of two lists of points (x, y) [m]."""
    return [(x - u) * (x - u) + (y - v) * (y - v) for (x, y), (u, v) in zip(a, b)]


def _least(a: float, b: float) -> float:
    """np.minimum's rule for two floats: the smaller, NaN when either is."""
    return a if a <= b or a != a else b


def _closest_approach_sq(r0, r1) -> float:
    """The smallest ‖r‖² [m²] on the straight segment from r0 to r1 [m]; NaN when an end is not finite."""
    (x0, y0), (x1, y1) = r0, r1
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return math.nan
    dx, dy = x1 - x0, y1 - y0
    dd = dx * dx + dy * dy
    s = -(x0 * dx + y0 * dy) / dd if dd > 0.0 else 0.0
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    x, y = x0 + s * dx, y0 + s * dy
    return x * x + y * y
