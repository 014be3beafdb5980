"""Deadlock: aircraft stopped off their plan, each waiting for another that will not move either.

An aircraft waits for another vehicle when it stands (speed below stop_speed) although its reference
moves on (not a planned hold, not finished), and that vehicle is the nearest one within reach × their Δ.
A deadlock is either a cycle of waiting (a waits for b, b for a: the crossing case) or a standstill in which
every unfinished aircraft waits and every vehicle it waits for stands still for good. It must last
hold_s [s] without a break before it is reported, so that a brief mutual stop while the barriers sort
out who goes first does not count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_HOLD_S = 15.0  # [s]
DEFAULT_STOP_SPEED = 0.2  # [m/s]
DEFAULT_REACH = 2.0  # × the pair's Δ


@dataclass(frozen=True)
class Member:
    """One vehicle as the detector sees it at a time: position [m], speed [m/s]; moving_plan: its reference
    still moves (an aircraft not on a planned hold); finished: reached its goal; scripted: a ground vehicle
    (still_for_good: it stands at the end of its path)."""

    name: str
    x: float
    y: float
    speed: float
    moving_plan: bool = True
    finished: bool = False
    scripted: bool = False
    still_for_good: bool = False


@dataclass(frozen=True)
class Deadlock:
    since: float  # [s]
    members: tuple[str, ...]
    reason: str


class DeadlockDetector:
    def __init__(self, safe: dict[tuple[str, str], float], *, hold_s: float = DEFAULT_HOLD_S,
                 stop_speed: float = DEFAULT_STOP_SPEED, reach: float = DEFAULT_REACH):
        self.safe = safe
        self.hold_s = float(hold_s)
        self.stop_speed = float(stop_speed)
        self.reach = float(reach)
        self._since: float | None = None
        self._members: tuple[str, ...] = ()

    def _delta(self, a: str, b: str) -> float:
        return self.safe[(a, b)] if (a, b) in self.safe else self.safe[(b, a)]

    def waits_for(self, members: list[Member]) -> dict[str, tuple[str, float]]:
        """name -> (the vehicle it waits for, distance [m]) for every aircraft that waits."""
        out = {}
        for m in members:
            if m.scripted or m.finished or not m.moving_plan or m.speed >= self.stop_speed:
                continue
            best = None
            for o in members:
                if o.name == m.name:
                    continue
                d = math.hypot(m.x - o.x, m.y - o.y)
                if d <= self.reach * self._delta(m.name, o.name) and (best is None or d < best[1]):
                    best = (o.name, d)
            if best is not None:
                out[m.name] = best
        return out

    def update(self, t: float, members: list[Member]) -> Deadlock | None:
        """Feed the situation at t [s]; a Deadlock once one has lasted hold_s, else None."""
        found = self._find(members)
        if not found:
            self._since, self._members = None, ()
            return None
        if found != self._members or self._since is None:
            self._since, self._members = t, found
        if t - self._since >= self.hold_s:
            return Deadlock(self._since, found, self._describe(found, members))
        return None

    def _find(self, members: list[Member]) -> tuple[str, ...]:
        waits = self.waits_for(members)
        for start in waits:  # a cycle in the waits-for graph (each aircraft waits for at most one)
            seen = [start]
            nxt = waits[start][0]
            while nxt in waits and nxt not in seen:
                seen.append(nxt)
                nxt = waits[nxt][0]
            if nxt in seen:
                return tuple(sorted(seen[seen.index(nxt):]))
        by_name = {m.name: m for m in members}
        active = [m for m in members if not m.scripted and not m.finished]
        if active and all(m.name in waits for m in active):
            blockers = {waits[m.name][0] for m in active}
            if all(_stands_for_good(by_name[b], waits, self.stop_speed) for b in blockers):
                return tuple(sorted(m.name for m in active))
        return ()

    def _describe(self, names: tuple[str, ...], members: list[Member]) -> str:
        waits = self.waits_for(members)
        parts = [f"{n} waits for {waits[n][0]} {waits[n][1]:.1f} m away" for n in names if n in waits]
        return (f"deadlock: {', '.join(names)} stopped since t = {self._since:.1f} s although their references "
                f"move on ({'; '.join(parts)})")


def _stands_for_good(m: Member, waits: dict, stop_speed: float) -> bool:
    if m.scripted:
        return m.still_for_good
    return m.finished or (m.name in waits and m.speed < stop_speed)
