"""Separation between every pair on plant states: the traffic part of the safety verdict.

The loop feeds each aircraft's plant states (time [s], position [m]) as they happen; scripted vehicles are
known at any time. For each pair (at least one of them an aircraft) the distance is evaluated at every plant
step of any aircraft (and at least every GRID_S), each member's position linearly interpolated between its
own plant steps (exact when they step together; an aircraft not yet started stands at its start, one that
has finished at its last state), and the closest approach between two evaluated times counts too (both move
on straight lines between them), as the safety monitor judges obstacles over each plant step. A distance
below the pair's safe distance Δ, or one that is not finite, is a violation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.traffic.sizes import pair_key

GRID_S = 0.01  # [s] the least often a pair is judged
CHUNK_S = 10.0  # [s] the longest span evaluated at once: a long wait (a start_time of hours) in bounded pieces


@dataclass
class PairRecord:
    """What one pair did: least distance [m] and when [s], its Δ [m], time spent closer than Δ [s]."""

    a: str
    b: str
    safe_distance: float
    min_distance: float = math.inf
    at: float | None = None
    violation_s: float = 0.0
    non_finite: bool = False

    @property
    def margin(self) -> float:
        """Least distance − Δ [m]; −inf when a distance was not finite."""
        return -math.inf if self.non_finite else self.min_distance - self.safe_distance

    def as_dict(self) -> dict:
        finite = math.isfinite(self.min_distance)
        return {
            "min_distance_m": self.min_distance if finite else None,
            "safe_distance_m": self.safe_distance,
            "margin_m": self.margin if math.isfinite(self.margin) else None,
            "at_s": self.at,
            "violation_s": self.violation_s,
            "non_finite": self.non_finite,
        }


class _Samples:
    def __init__(self):
        self.t: list[float] = []
        self.x: list[float] = []
        self.y: list[float] = []

    def add(self, t: float, x: float, y: float):
        self.t.append(t)
        self.x.append(x)
        self.y.append(y)

    def trim(self, before: float):
        """Drop samples older than the last one at or before `before` (kept for interpolation)."""
        k = int(np.searchsorted(self.t, before, side="right")) - 1
        if k > 0:
            del self.t[:k], self.x[:k], self.y[:k]

    def at(self, t: np.ndarray) -> np.ndarray:
        if not self.t:
            return np.full(t.shape + (2,), np.nan)
        return np.column_stack([np.interp(t, self.t, self.x), np.interp(t, self.t, self.y)])


class SeparationMonitor:
    """Pairwise distances on plant states, in windows of window_s [s] for the log and plots.

    aircraft: names fed by add(); vehicles: name -> track with position(t) (exact); safe[(a, b)]: Δ [m].
    """

    def __init__(self, aircraft: list[str], vehicles: dict[str, object], safe: dict[tuple[str, str], float],
                 window_s: float = 0.1):
        self.vehicles = dict(vehicles)
        self.window_s = float(window_s)
        self._samples = {name: _Samples() for name in aircraft}
        names = list(aircraft) + list(vehicles)
        self.pairs: dict[str, PairRecord] = {}
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                if a in self._samples or b in self._samples:
                    d = safe[(a, b)] if (a, b) in safe else safe[(b, a)]
                    self.pairs[pair_key(a, b)] = PairRecord(a, b, float(d))
        self._done = -math.inf  # distances are evaluated up to here
        self._last_t: dict[str, float] = {}
        self._last_rel: dict[str, np.ndarray] = {}  # per pair: the last evaluated relative position [m]
        # per pair: evaluated times [s], distances [m] (NaN: not finite), unsafe time of each sample [s]
        self._pending: dict[str, tuple[list, list, list]] = {k: ([], [], []) for k in self.pairs}
        # (window start [s], {pair: (least distance [m] or NaN when one was not finite, time unsafe [s])})
        self.windows: list[tuple[float, dict[str, tuple[float, float]]]] = []

    def add(self, name: str, t: float, p) -> None:
        self._samples[name].add(float(t), float(p[0]), float(p[1]))

    def flush(self, until: float) -> None:
        """Evaluate every pair at the plant steps in (last flush, until] [s], CHUNK_S at a time."""
        while until > self._done:
            start = self._done if math.isfinite(self._done) else 0.0
            self._flush_to(until if until - start <= CHUNK_S else start + CHUNK_S)

    def _flush_to(self, until: float) -> None:
        times = self._times(until)
        for rec in self.pairs.values():
            if times.size:
                self._evaluate(rec, times)
        self._window(until)
        self._done = until
        for s in self._samples.values():
            s.trim(until)

    def _times(self, until: float) -> np.ndarray:
        """Every aircraft's plant steps in (last flush, until], and a uniform grid of GRID_S in between: every
        pair is judged at every plant step of anyone, and while nobody steps (aircraft waiting to start, a
        vehicle moving) at least every GRID_S."""
        parts = [np.asarray(s.t) for s in self._samples.values()]
        lo = self._done if math.isfinite(self._done) else 0.0
        parts.append(np.arange(math.floor(lo / GRID_S) + 1, math.floor(until / GRID_S + 1e-9) + 1) * GRID_S)
        times = np.unique(np.concatenate(parts + [np.array([until])]))
        return times[(times > self._done) & (times <= until)]

    def _position(self, name: str, t: np.ndarray) -> np.ndarray:
        if name in self._samples:
            return self._samples[name].at(t)
        return np.asarray(self.vehicles[name].position(t), dtype=float).reshape(t.shape + (2,))

    def _evaluate(self, rec: PairRecord, t: np.ndarray) -> None:
        """Distances at times t, each the least over the step that ends there: both members move on straight
        lines between the evaluated times (their plant steps are among them), so the closest approach on the
        straight relative path counts, as the safety monitor judges obstacles."""
        rel = self._position(rec.a, t) - self._position(rec.b, t)
        key = pair_key(rec.a, rec.b)
        prev = self._last_t.get(key)
        before = self._last_rel.get(key)
        start = rel[:1] if before is None else before[None, :]
        seg_from = np.concatenate([start, rel[:-1]])
        step = rel - seg_from
        length2 = np.sum(step * step, axis=1)
        tau = np.clip(-np.sum(seg_from * step, axis=1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        closest = seg_from + tau[:, None] * step
        d = np.minimum(np.hypot(*closest.T), np.hypot(*rel.T))
        spans = np.diff(np.concatenate([[t[0] if prev is None else prev], t]))
        self._last_t[key] = float(t[-1])
        self._last_rel[key] = rel[-1].copy()
        bad = ~np.all(np.isfinite(rel), axis=1) | ~np.isfinite(d)
        if bad.any():
            rec.non_finite = True
        unsafe = bad | (d < rec.safe_distance)
        rec.violation_s += float(np.sum(spans[unsafe]))
        finite = np.where(bad, np.inf, d)
        k = int(np.argmin(finite))
        if finite[k] < rec.min_distance:
            rec.min_distance, rec.at = float(finite[k]), float(t[k])
        self._pending[key][0].extend(t.tolist())
        self._pending[key][1].extend(np.where(bad, np.nan, d).tolist())
        self._pending[key][2].extend(np.where(unsafe, spans, 0.0).tolist())

    def _window(self, until: float) -> None:
        """Fold the evaluated distances into the windows [k w, (k+1) w) that have ended by `until`."""
        w = self.window_s
        complete = math.floor(until / w + 1e-9)
        rows: dict[int, dict[str, tuple[float, float]]] = {}
        for key, (ts, ds, us) in self._pending.items():
            if not ts:
                continue
            t, d, unsafe = np.asarray(ts), np.asarray(ds), np.asarray(us)
            k = np.floor(t / w + 1e-9).astype(int)
            done = k < complete
            if done.any():  # times are in order: each window is one run of k (np.minimum keeps a NaN)
                windows, first = np.unique(k[done], return_index=True)
                least = np.minimum.reduceat(d[done], first)
                unsafe_s = np.add.reduceat(unsafe[done], first)
                for window, lo, un in zip(windows.tolist(), least.tolist(), unsafe_s.tolist()):
                    rows.setdefault(int(window), {})[key] = (float(lo), float(un))
            self._pending[key] = (t[~done].tolist(), d[~done].tolist(), unsafe[~done].tolist())
        self.windows += [(k * w, rows[k]) for k in sorted(rows)]

    def close(self, until: float) -> None:
        """Evaluate what is left and fold the last, partial window."""
        self.flush(until)
        self._window(until + self.window_s)

    def least(self) -> PairRecord | None:
        """The pair with the least margin (distance − Δ)."""
        return min(self.pairs.values(), key=lambda r: r.margin, default=None)
