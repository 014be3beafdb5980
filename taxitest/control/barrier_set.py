"""The barriers a controller enforces: the reference corridor (optional) and one per obstacle."""

from __future__ import annotations

from typing import Sequence

from taxitest.barriers import DiscBarrier, obstacle_barrier, reference_barrier
from taxitest.interfaces import Reference
from taxitest.obstacles import Obstacle


def make_barriers(
    reference: Reference,
    obstacles: Sequence[Obstacle],
    *,
    w: float,
    alpha_ref: tuple[float, float],
    alpha_obs: tuple[float, float],
    reference_cbf: bool = True,
) -> list[DiscBarrier]:
    """[reference barrier (when enabled)] + [one barrier per obstacle, Δ = obstacle.safe_distance]."""
    barriers = []
    if reference_cbf:
        barriers.append(reference_barrier(reference, w, *_pair(alpha_ref, "alpha_ref")))
    barriers.extend(obstacle_barrier(o, *_pair(alpha_obs, "alpha_obs")) for o in obstacles)
    return barriers


def _pair(alpha, name: str) -> tuple[float, float]:
    a0, a1 = (float(a) for a in alpha)
    if not (a0 > 0.0 and a1 > 0.0):
        raise ValueError(f"{name} must be two positive gains (α0, α1) [1/s], got {alpha!r}")
    return a0, a1
