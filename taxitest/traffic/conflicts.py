"""The conflict check on timed tracks: pairs whose planned positions come closer than they must keep.

A track is anything with position(t) -> (..., 2) [m] on the run's clock [s]: an aircraft's (re-timed)
reference, held at its start before it departs and at its goal after it arrives, or a ground vehicle's
path. The check samples every track on one time grid and reports each maximal interval in which a pair
is closer than its required separation [m] as a Conflict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

DEFAULT_CHECK_STEP_S = 0.1  # [s] grid of the check; 2 m at a closing speed of 20 m/s


@dataclass(frozen=True)
class Conflict:
    """Tracks a and b are closer than `required` [m] from t_start to t_end [s], closest (distance [m]) at t_min;
    point: the midpoint between them then [m]."""

    a: str
    b: str
    t_start: float
    t_end: float
    t_min: float
    distance: float
    required: float
    point: tuple[float, float]


def time_grid(end: float, step: float = DEFAULT_CHECK_STEP_S) -> np.ndarray:
    """0, step, 2 step, … up to and including end [s]."""
    n = int(np.ceil(max(end, 0.0) / step - 1e-9))
    return np.arange(n + 1) * step


def sample_tracks(tracks: Mapping[str, object], t: np.ndarray) -> dict[str, np.ndarray]:
    """Each track's positions on the grid, (len(t), 2) [m]."""
    return {name: np.asarray(track.position(t), dtype=float) for name, track in tracks.items()}


def pair_conflicts(name_a: str, pa: np.ndarray, name_b: str, pb: np.ndarray, t: np.ndarray,
                   required: float) -> list[Conflict]:
    """The conflicts of one pair from positions sampled at times t: every run of samples closer than required."""
    d = np.hypot(*(pa - pb).T)
    close = d < required
    if not close.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], close.astype(np.int8), [0]])))
    out = []
    for i0, i1 in zip(edges[::2], edges[1::2]):  # samples i0 .. i1-1 are close
        k = i0 + int(np.argmin(d[i0:i1]))
        mid = 0.5 * (pa[k] + pb[k])
        out.append(Conflict(name_a, name_b, float(t[i0]), float(t[i1 - 1]), float(t[k]), float(d[k]), float(required),
                            (float(mid[0]), float(mid[1]))))
    return out


def find_conflicts(tracks: Mapping[str, object], required: Mapping[tuple[str, str], float], t: np.ndarray,
                   pairs: Sequence[tuple[str, str]] | None = None,
                   positions: Mapping[str, np.ndarray] | None = None) -> list[Conflict]:
    """Every conflict among the given pairs (default: all pairs of tracks), ordered by when it begins.

    required[(a, b)]: the separation [m] the pair's tracks must keep; positions: the tracks already sampled
    on t (to reuse across calls)."""
    positions = dict(positions) if positions is not None else sample_tracks(tracks, t)
    names = list(tracks)
    if pairs is None:
        pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    found = []
    for a, b in pairs:
        need = required[(a, b)] if (a, b) in required else required[(b, a)]
        found += pair_conflicts(a, positions[a], b, positions[b], t, need)
    return sorted(found, key=lambda c: (c.t_start, c.a, c.b))


def arrival_time(positions: np.ndarray, t: np.ndarray, point, radius: float) -> float:
    """The first time [s] a sampled track comes within radius [m] of a point (when it never does, the first
    time it comes closest): when it reaches the point's neighbourhood."""
    d = np.hypot(*(positions - np.asarray(point, dtype=float)).T)
    inside = np.flatnonzero(d <= max(radius, d.min() + 1e-6))
    return float(t[inside[0]])
