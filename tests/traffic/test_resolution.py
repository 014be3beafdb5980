"""The conflict check on timed tracks and its resolution by holds: known answers on straight crossings."""

import numpy as np
import pytest

from taxitest.reference import build_reference
from taxitest.traffic.conflicts import find_conflicts, pair_conflicts, sample_tracks, time_grid
from taxitest.traffic.priority import PriorityRule
from taxitest.traffic.resolution import Agent, resolve_conflicts
from taxitest.traffic.timing import RetimedReference
from taxitest.traffic.vehicles import GroundVehicle, VehicleSpec


def straight(a, b, speed=3.0, delay=0.0):
    return RetimedReference(build_reference(np.array([a, b], dtype=float), turn_radius=5.0, speed=speed),
                            start_delay=delay)


def agent(name, a, b, nodes_every=50.0, rank=0, speed=3.0, delay=0.0, runway=None):
    ref = straight(a, b, speed, delay)
    points = [(s, f"{name}{i}") for i, s in enumerate(np.arange(0.0, ref.length, nodes_every))]
    return Agent(name, ref, points, rank, runway_spans=[runway] if runway else [])


def least_distance(refs: dict, step=0.05):
    t = time_grid(max(r.duration for r in refs.values()) + 5.0, step)
    p = sample_tracks(refs, t)
    names = list(refs)
    return min(float(np.min(np.hypot(*(p[a] - p[b]).T))) for i, a in enumerate(names) for b in names[i + 1:])


def test_two_tracks_through_one_point_at_the_same_time_conflict_there():
    # a: west to east through (0, 0) at t = 50 s; b: south to north through (0, 0) at t = 50 s
    tracks = {"a": straight((-150, 0), (150, 0)), "b": straight((0, -150), (0, 150))}
    t = time_grid(110.0)
    conflicts = find_conflicts(tracks, {("a", "b"): 30.0}, t)
    assert len(conflicts) == 1
    c = conflicts[0]
    assert c.t_min == pytest.approx(50.0, abs=0.06) and c.distance == pytest.approx(0.0, abs=0.5)
    # closer than 30 m while both are within 30/√2 m... of the crossing: |t − 50| < 30 / (3 √2)
    assert c.t_start == pytest.approx(50.0 - 30 / (3 * np.sqrt(2)), abs=0.11)
    assert c.point == pytest.approx((0.0, 0.0), abs=0.5)


def test_no_conflict_when_one_passes_long_before():
    tracks = {"a": straight((-150, 0), (150, 0)), "b": straight((0, -150), (0, 150), delay=40.0)}
    assert find_conflicts(tracks, {("a", "b"): 30.0}, time_grid(160.0)) == []


def test_the_later_one_holds_at_its_last_node_before_the_crossing_and_the_tracks_then_keep_separation():
    a = agent("a", (-150, 0), (150, 0), rank=0)
    b = agent("b", (0, -160), (0, 150), rank=1)  # reaches the crossing 3.3 s after a: first come, a goes first
    res = resolve_conflicts([a, b], {}, {("a", "b"): 30.0})
    assert [h.aircraft for h in res.holds] == ["b"] and res.unresolved == []
    hold = res.holds[0]
    assert hold.gives_way_to == "a" and "first" in hold.why
    # b's nodes are at s = 0, 50, 100 (y = -160, -110, -60); the conflict begins about 7 m before the crossing
    # at y = -21, so the last node before it is s = 100, 60 m before the crossing, clear of a's track
    assert hold.s == pytest.approx(100.0) and hold.node == "b2"
    assert least_distance(res.references) >= 30.0 - 0.2
    assert res.references["a"] is a.reference  # the one with priority keeps its timing


def test_a_tie_goes_to_the_aircraft_listed_first_and_an_order_rule_overrides_it():
    a = agent("a", (-150, 0), (150, 0), rank=0)
    b = agent("b", (0, -150), (0, 150), rank=1)
    assert resolve_conflicts([a, b], {}, {("a", "b"): 30.0}).holds[0].aircraft == "b"
    ordered = resolve_conflicts([a, b], {}, {("a", "b"): 30.0}, PriorityRule(order=("b", "a")))
    assert ordered.holds[0].aircraft == "a" and "order" in ordered.holds[0].why
    assert least_distance(ordered.references) >= 30.0 - 0.2


def test_a_crossing_gives_way_to_the_runway_even_when_it_arrives_first():
    runway = agent("rwy", (-300, 0), (300, 0), speed=6.0, rank=1, runway=(0.0, 600.0, "09/27"))
    crossing = agent("x", (0, -135), (0, 150), rank=0)  # at the crossing at t = 45 s, the runway one at 50 s
    res = resolve_conflicts([crossing, runway], {}, {("x", "rwy"): 30.0})
    assert [h.aircraft for h in res.holds] == ["x"] and "runway 09/27" in res.holds[0].why
    assert least_distance(res.references) >= 30.0 - 0.2
    plain = resolve_conflicts([crossing, runway], {}, {("x", "rwy"): 30.0}, PriorityRule(runway_first=False))
    assert [h.aircraft for h in plain.holds] == ["rwy"]


def test_aircraft_give_way_to_a_ground_vehicle():
    tug = GroundVehicle(VehicleSpec("tug", ((0, -60), (0, 60)), speed=2.0, start_time=19.0))
    ac = agent("a", (-150, 0), (150, 0))
    res = resolve_conflicts([ac], {"tug": tug}, {("a", "tug"): 15.0})
    assert [(h.aircraft, h.gives_way_to) for h in res.holds] == [("a", "tug")]
    t = time_grid(res.references["a"].duration + 5, 0.05)
    d = np.hypot(*(res.references["a"].position(t) - tug.position(t)).T)
    assert d.min() >= 15.0 - 0.2


def test_a_faster_follower_is_held_until_it_no_longer_catches_up():
    lead = agent("lead", (0, 0), (600, 0), speed=2.0, rank=0)
    follower = agent("follow", (-40, 0), (400, 0), speed=4.0, rank=1, delay=5.0)
    res = resolve_conflicts([lead, follower], {}, {("follow", "lead"): 25.0})
    assert res.unresolved == [] and {h.aircraft for h in res.holds} == {"follow"}
    assert least_distance(res.references) >= 25.0 - 0.2


def test_a_follower_whose_goal_the_leader_passes_later_can_wait():
    # the follower's goal lies on the leader's path; it must wait until the leader has passed it
    lead = agent("lead", (0, 0), (600, 0), speed=2.0, rank=0)
    follower = agent("follow", (-40, 0), (100, 0), speed=4.0, rank=1, delay=5.0)
    res = resolve_conflicts([lead, follower], {}, {("follow", "lead"): 25.0})
    assert res.unresolved == [] and least_distance(res.references) >= 25.0 - 0.2


def test_when_the_leader_stops_on_the_followers_goal_the_conflict_stays_unresolved():
    lead = agent("lead", (0, 0), (300, 0), speed=2.0, rank=0)
    follower = agent("follow", (-40, 0), (300, 0), speed=2.0, rank=1, delay=5.0)
    res = resolve_conflicts([lead, follower], {}, {("follow", "lead"): 25.0})
    assert res.unresolved and res.unresolved[-1].point == pytest.approx((300.0, 0.0), abs=13.0)


def test_a_conflict_no_hold_can_clear_is_reported_unresolved():
    # both start 10 m apart: standing at their starts they already conflict
    a = agent("a", (0, 0), (0, 200))
    b = agent("b", (10, 0), (10, -200), rank=1)
    res = resolve_conflicts([a, b], {}, {("a", "b"): 30.0})
    assert res.holds == [] and len(res.unresolved) == 1
    assert res.unresolved[0].t_start == 0.0


def test_pair_conflicts_splits_separate_encounters():
    t = np.arange(0.0, 10.0, 0.5)
    pa = np.column_stack([t, np.zeros_like(t)])
    pb = np.column_stack([np.where((t < 2) | (t > 7), t, 100.0), np.zeros_like(t)])
    found = pair_conflicts("a", pa, "b", pb, t, 1.0)
    assert [(c.t_start, c.t_end) for c in found] == [(0.0, 1.5), (7.5, 9.5)]


def test_when_a_goal_lies_on_another_path_the_one_parking_there_waits_until_the_other_has_passed():
    """g ends at the crossing point (it parks there for good); x passes it later. Holding x can never clear
    the parked g, so g holds before its goal until x is through (and no hold grows without end)."""
    x = agent("x", (-150, 0), (150, 0), rank=1)  # at (0, 0) at t = 50 s
    g = agent("g", (0, -140), (0, 0), rank=0)  # parks at (0, 0) from t = 47 s
    res = resolve_conflicts([g, x], {}, {("g", "x"): 30.0})
    assert res.unresolved == [] and [h.aircraft for h in res.holds] == ["g"]
    assert res.holds[0].duration < 60.0
    assert least_distance(res.references) >= 30.0 - 0.2


def test_an_aircraft_is_held_at_most_max_hold_s_in_all():
    lead = agent("lead", (0, 0), (300, 0), speed=2.0, rank=0)
    follower = agent("follow", (-40, 0), (300, 0), speed=2.0, rank=1, delay=5.0)
    res = resolve_conflicts([lead, follower], {}, {("follow", "lead"): 25.0}, max_hold_s=30.0)
    assert sum(h.duration for h in res.holds if h.aircraft == "follow") <= 30.0
    assert res.unresolved
