"""Who gives way in a conflict: the priority rules.

In this order: a ground vehicle keeps its schedule (aircraft give way to it: a scripted vehicle cannot be
re-timed); an aircraft on a runway keeps going and the one crossing or entering it gives way (runway_first);
then the scenario's rule: "first_come" (default: the aircraft that first comes within half the required
separation of the conflict point goes first; of two on one taxiway, the one ahead) or an explicit order of
names, highest priority first (names not listed rank below, by first come).
Ties in arrival (within TIE_S) go to the aircraft listed first in the scenario (the ego before traffic).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from taxitest.traffic.conflicts import Conflict, arrival_time

TIE_S = 0.5  # [s] arrivals closer than this count as simultaneous


@dataclass(frozen=True)
class PriorityRule:
    order: tuple[str, ...] = ()  # explicit ranking, highest first; empty: first come
    runway_first: bool = True  # an aircraft on a runway has priority over one crossing it


@dataclass(frozen=True)
class Party:
    """What the rules need to know of one side of a conflict."""

    name: str
    rank: int  # position in the scenario (0: the ego)
    is_vehicle: bool
    runway_at: Callable[[float], str | None]  # the runway this party's track is on at time t [s], or None


@dataclass(frozen=True)
class Decision:
    yielder: str
    keeps_going: str
    why: str


def who_yields(conflict: Conflict, a: Party, b: Party, positions: dict[str, np.ndarray], t: np.ndarray,
               rule: PriorityRule) -> Decision | None:
    """The party that gives way in a conflict between a and b (None when both are ground vehicles)."""
    if a.is_vehicle and b.is_vehicle:
        return None
    if a.is_vehicle or b.is_vehicle:
        veh, ac = (a, b) if a.is_vehicle else (b, a)
        return Decision(ac.name, veh.name, f"ground vehicle {veh.name} keeps its schedule")
    if rule.runway_first:
        rw_a, rw_b = a.runway_at(conflict.t_min), b.runway_at(conflict.t_min)
        if bool(rw_a) != bool(rw_b):
            on, off = (a, b) if rw_a else (b, a)
            return Decision(off.name, on.name, f"{on.name} is on runway {rw_a or rw_b}")
    if rule.order:
        rank = {name: i for i, name in enumerate(rule.order)}
        ra, rb = rank.get(a.name, len(rank)), rank.get(b.name, len(rank))
        if ra != rb:
            hi, lo = (a, b) if ra < rb else (b, a)
            return Decision(lo.name, hi.name, f"priority order ranks {hi.name} above {lo.name}")
    arrive_a = arrival_time(positions[a.name], t, conflict.point, 0.5 * conflict.required)
    arrive_b = arrival_time(positions[b.name], t, conflict.point, 0.5 * conflict.required)
    if abs(arrive_a - arrive_b) > TIE_S:
        first, second = (a, b) if arrive_a < arrive_b else (b, a)
        early, late = sorted((arrive_a, arrive_b))
        return Decision(second.name, first.name,
                        f"{first.name} reaches the conflict point first (t = {early:.1f} s vs {late:.1f} s)")
    first, second = (a, b) if a.rank < b.rank else (b, a)
    return Decision(second.name, first.name, f"both reach the conflict point at t = {arrive_a:.1f} s; "
                                             f"{first.name} is listed first")
