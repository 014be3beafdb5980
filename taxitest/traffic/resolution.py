"""Conflict resolution before the barriers must act: re-time the reference of the aircraft that gives way.

Round by round, the earliest conflict between the timed tracks (taxitest.traffic.conflicts) is resolved by
a hold of the aircraft that gives way (taxitest.traffic.priority): it stops at the last of its hold points
(its route's nodes, hold-short points among them, or its start) before the point where the conflict
begins, and stands there for the shortest time (to HOLD_RESOLUTION_S) after which its track no longer
conflicts with the other's on the stretch from that hold point through the old conflict. If no hold point
of the one that should give way works, the other one is tried; a conflict neither can resolve is kept as
unresolved (the barriers must then act), and so are later conflicts of that pair at the same place. Holds
only delay, so new conflicts that a hold makes with a third party are found and resolved in later rounds;
an aircraft is held at most max_hold_s in all (which ends any ping-pong of holds between several).

The required separation of a pair's tracks is its safe distance Δ plus a buffer: with the default buffer
w_a + w_b (both corridor half-widths) and both aircraft inside their corridors (h_ref ≥ 0), tracks that
keep Δ + w_a + w_b keep the aircraft themselves at least Δ apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from taxitest.traffic.conflicts import Conflict, find_conflicts, pair_conflicts, sample_tracks, time_grid
from taxitest.traffic.priority import Party, PriorityRule, who_yields
from taxitest.traffic.timing import Hold, RetimedReference

HOLD_RESOLUTION_S = 0.5  # [s] holds are found to within this
DEFAULT_MAX_HOLD_S = 600.0  # [s] the longest single hold tried
TAIL_S = 5.0  # [s] the check runs this long past the last track's end (everything stands still after it)
SKIP_GRID_M = 20.0  # [m] conflicts of one pair within this of an unresolvable one are the same, unresolvable


@dataclass
class Agent:
    """An aircraft as the resolution sees it: its timed reference and where it may hold.

    hold_points: (s [m] along the path, name) of the route's nodes, the start (s = 0) included;
    runway_spans: (s0, s1 [m], runway name) of the route's stretches on a runway."""

    name: str
    reference: RetimedReference
    hold_points: list[tuple[float, str]]
    rank: int = 0
    runway_spans: list[tuple[float, float, str]] = field(default_factory=list)

    def runway_at(self, reference: RetimedReference, t: float) -> str | None:
        s = float(reference.sample(t).s)
        for s0, s1, name in self.runway_spans:
            if s0 - 1e-6 <= s <= s1 + 1e-6 and float(reference.sample(t).speed) > 0.0:
                return name
        return None


@dataclass(frozen=True)
class HoldDecision:
    """aircraft holds at `node` (path length s [m]) from t_stop for duration [s], giving way to gives_way_to."""

    aircraft: str
    node: str
    s: float
    t_stop: float
    duration: float
    gives_way_to: str
    why: str
    conflict: Conflict

    def as_dict(self) -> dict:
        c = self.conflict
        return {
            "aircraft": self.aircraft, "node": self.node, "s_m": round(self.s, 2), "t_stop_s": round(self.t_stop, 2),
            "duration_s": round(self.duration, 2), "gives_way_to": self.gives_way_to, "why": self.why,
            "conflict": {"t_start_s": c.t_start, "t_end_s": c.t_end, "distance_m": round(c.distance, 2),
                         "required_m": round(c.required, 2), "point": [round(v, 1) for v in c.point]},
        }


@dataclass
class Resolution:
    references: dict[str, RetimedReference]
    holds: list[HoldDecision]
    unresolved: list[Conflict]


def resolve_conflicts(agents: list[Agent], vehicles: Mapping[str, object], required: Mapping[tuple[str, str], float],
                      rule: PriorityRule | None = None, *, step: float = 0.1,
                      max_hold_s: float = DEFAULT_MAX_HOLD_S, max_rounds: int | None = None) -> Resolution:
    """Holds that clear every conflict the rules can resolve. vehicles: name -> track with position(t) and
    duration; required[(a, b)]: separation of the pair's tracks [m] (either order); step: the check's grid [s]."""
    rule = rule or PriorityRule()
    by_name = {a.name: a for a in agents}
    refs = {a.name: a.reference for a in agents}
    holds: list[HoldDecision] = []
    unresolved: list[Conflict] = []
    skipped: set[tuple[str, str, int]] = set()
    names = list(refs) + list(vehicles)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:] if a in refs or b in refs]
    rounds = max_rounds if max_rounds is not None else 20 * max(1, len(pairs))
    for round_ in range(rounds + 1):
        tracks = {**refs, **vehicles}
        t = time_grid(max(tr.duration for tr in tracks.values()) + TAIL_S, step)
        positions = sample_tracks(tracks, t)
        open_conflicts = [c for c in find_conflicts(tracks, required, t, pairs, positions)
                          if _where(c) not in skipped]
        if not open_conflicts:
            break
        if round_ == rounds:  # out of rounds: what is left stays for the barriers
            unresolved += open_conflicts
            break
        c = open_conflicts[0]
        parties = {n: _party(n, by_name, refs, names) for n in (c.a, c.b)}
        decision = who_yields(c, parties[c.a], parties[c.b], positions, t, rule)
        found = None
        if decision is not None:
            order = [(decision.yielder, decision.keeps_going, decision.why)]
            if decision.keeps_going in by_name:
                order.append((decision.keeps_going, decision.yielder,
                              f"{decision.yielder} has no hold point clear of {decision.keeps_going}"))
            for yielder, other, why in order:
                budget = max_hold_s - sum(h.duration for h in holds if h.aircraft == yielder)
                if budget < HOLD_RESOLUTION_S:
                    continue  # held as long as it may be in all
                found = _plan_hold(by_name[yielder], refs[yielder], other, tracks[other], c, required, t, step,
                                   budget)
                if found is not None:
                    hold, node, t_stop = found
                    refs[yielder] = refs[yielder].with_hold(hold)
                    holds.append(HoldDecision(yielder, node, hold.s, t_stop, hold.duration, other, why, c))
                    break
        if found is None:
            unresolved.append(c)
            skipped.add(_where(c))
    return Resolution(refs, holds, unresolved)


def _where(c: Conflict) -> tuple[str, str, int, int]:
    """A conflict's pair and place (to SKIP_GRID_M): an unresolvable one stays so when holds move it in time."""
    return c.a, c.b, round(c.point[0] / SKIP_GRID_M), round(c.point[1] / SKIP_GRID_M)


def _party(name: str, by_name: dict[str, Agent], refs: dict, names: list[str]) -> Party:
    if name in by_name:
        agent, ref = by_name[name], refs[name]
        return Party(name, agent.rank, False, lambda t: agent.runway_at(ref, t))
    return Party(name, len(names) + names.index(name), True, lambda t: None)


def _required(required, a: str, b: str) -> float:
    return required[(a, b)] if (a, b) in required else required[(b, a)]


def _plan_hold(agent: Agent, ref: RetimedReference, other: str, other_track, c: Conflict, required, t: np.ndarray,
               step: float, max_hold_s: float):
    """(Hold, node name, stop time [s]) at the last hold point before the conflict that clears it, or None.

    Each trial is checked on a grid that runs past its own (longer) end, against the other's track sampled
    on that grid: a hold that only pushes the conflict beyond the round's grid does not count."""
    me = agent.name
    s_track = np.asarray(ref.sample(t).s)
    s_enter = float(s_track[np.searchsorted(t, c.t_start)])
    s_exit = float(s_track[min(np.searchsorted(t, c.t_end), len(t) - 1)])
    need = _required(required, me, other)
    candidates = sorted({(round(s, 6), name) for s, name in agent.hold_points if s < s_enter - 1e-6}, reverse=True)
    others_end = float(t[-1])

    def clear(s_hold: float, duration: float, for_good: bool) -> bool:
        """No conflict with the other begins on the stretch the hold changes (for_good: to the end of the
        route; else up to the old conflict's exit)."""
        trial = ref.with_hold(Hold(s_hold, duration))
        grid = time_grid(max(others_end, trial.duration + TAIL_S), step)
        p_me = trial.position(grid)
        changed = np.flatnonzero(np.any(np.abs(p_me - ref.position(grid)) > 1e-6, axis=1))
        first = int(changed[0]) if changed.size else len(grid)
        s_me = np.asarray(trial.sample(grid).s)
        for k in pair_conflicts(me, p_me, other, np.asarray(other_track.position(grid)), grid, need):
            i = int(np.searchsorted(grid, k.t_start))
            if i >= first - 1 and (for_good or s_me[i] <= s_exit + 1e-6):
                return False
        return True

    for for_good in (True, False):  # one hold that clears the pair for good, else one for this encounter
        for s_hold, node in candidates:
            duration = _shortest(lambda d, s_hold=s_hold, for_good=for_good: clear(s_hold, d, for_good), max_hold_s)
            if duration is not None:
                trial = ref.with_hold(Hold(s_hold, duration))
                grid = time_grid(trial.duration + TAIL_S, step)
                t_stop = float(grid[np.flatnonzero(np.asarray(trial.sample(grid).s) >= s_hold - 1e-6)[0]])
                return Hold(s_hold, duration, f"gives way to {other}"), node, t_stop
    return None


def _shortest(clear, max_hold_s: float) -> float | None:
    """The shortest duration in (0, max_hold_s] with clear(duration), by doubling then bisection to
    HOLD_RESOLUTION_S (the last duration checked is always one that cleared)."""
    low, high = 0.0, HOLD_RESOLUTION_S
    while not clear(high):
        low = high
        high *= 2.0
        if high > max_hold_s:
            if low >= max_hold_s or not clear(max_hold_s):
                return None
            high = max_hold_s
            break
    while high - low > HOLD_RESOLUTION_S:
        mid = 0.5 * (low + high)
        if clear(mid):
            high = mid
        else:
            low = mid
    return high
