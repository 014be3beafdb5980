"""The safety conditions evaluated on the PLANT's states (not the controller's predictions).

h_ref = ½(w² − ‖p − p_ref(t)‖²) and h_o = ½(‖p − p_o(t)‖² − Δ_o²): the run is safe while both are ≥ 0.
A position or barrier value that is not finite (NaN, ±inf) proves nothing, so it counts as a violation;
"no obstacles" is a fact of the scenario (h_obs is None), never read from a missing value.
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
    h_obs: np.ndarray | None  # (k,) the smallest over the obstacles [m²]; None: the scenario has no obstacles
    ref: object  # the reference sampled at the k times (taxitest.reference.ReferenceSample)
    unsafe: np.ndarray  # (k,) bool: a condition violated, or a position or barrier value not finite
    finite: bool  # every position and barrier value is finite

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

    def judge(self, t, p) -> Judgement:
        """Safety at times t [s] (k,) and positions p [m] (k, 2)."""
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        ref = self.reference.sample(t)
        h_ref = 0.5 * (self.w**2 - np.sum((p - ref.p) ** 2, axis=-1))
        h_obs = None
        for ob in self.obstacles:
            h = 0.5 * (np.sum((p - ob.position(t)) ** 2, axis=-1) - ob.safe_distance**2)
            h_obs = h if h_obs is None else np.minimum(h_obs, h)  # NaN propagates: a NaN is never hidden
        finite_rows = np.isfinite(h_ref) & np.all(np.isfinite(p), axis=-1)
        if h_obs is not None:
            finite_rows &= np.isfinite(h_obs)
        safe = finite_rows & (h_ref >= 0)
        if h_obs is not None:
            safe &= h_obs >= 0
        return Judgement(h_ref, h_obs, ref, ~safe, bool(np.all(finite_rows)))

    def evaluate(self, t, p):
        """At times t [s] (k,) and positions p [m] (k, 2): h_ref [m²], the smallest h_obs [m²] (+inf
        without obstacles), each of shape (k,), and the reference sampled at t. Judge with judge()."""
        j = self.judge(t, p)
        h_obs = np.full(j.h_ref.shape, np.inf) if j.h_obs is None else j.h_obs
        return j.h_ref, h_obs, j.ref

    def robustness(self, t, p, p_ref):
        """The safety margin in metres at times t [s], positions p [m] (k, 2) and reference positions
        p_ref [m] (k, 2): min(w − ‖p − p_ref‖, min_i ‖p − o_i(t)‖ − Δ_i), shape (k,); negative is a
        violation, and a value that is not a number counts as one (−inf)."""
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        margin = self.w - np.linalg.norm(p - np.asarray(p_ref, dtype=float), axis=-1)
        for ob in self.obstacles:
            margin = np.minimum(margin, np.linalg.norm(p - ob.position(t), axis=-1) - ob.safe_distance)
        return np.where(np.isnan(margin), -np.inf, margin)
