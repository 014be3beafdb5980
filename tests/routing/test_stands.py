"""Stands: the parked heading is the start heading; a stand facing away from its exit starts with a
pushback; a goal stand is parked nose-in. Known answers on tiny airports (metres in the local frame)."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from taxitest.airport.geojson_file import read_geojson
from taxitest.airport.model import NodeKind
from taxitest.frames import heading_to_theta
from taxitest.reference import build_reference
from taxitest.routing import RoutePlanner, route_violations
from taxitest.routing.planner import PUSHBACK_STRAIGHT_M

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "pushback_apron.geojson"


@pytest.fixture(scope="module")
def apron():
    """Gate 1 at (0, 0) parked facing 180° on a spur north to A/G1 (0, 50) on taxiway A (y = 50);
    Gate 2 at (150, −10) south of A/G2 (150, 50), parked facing 180°; Gate 3 at (−60, 0) facing 0°."""
    return read_geojson(FIXTURE)


def test_a_stand_facing_away_from_its_only_exit_starts_with_a_pushback(apron):
    route = RoutePlanner(apron, 25.0, 120.0, pushback_radius_m=22.0).plan("Gate 1", "Gate 2")
    push = route.pushback
    assert push is not None and push.kind == "pushback"
    assert push.nodes == ("G1", "P")
    assert "facing away" in push.reason
    # the aircraft starts where it is parked, as it is parked
    assert route.start_theta == pytest.approx(heading_to_theta(180.0))
    assert push.start_theta == pytest.approx(heading_to_theta(180.0))
    # tail first north, the tail swung west: it is left on taxiway A facing east, towards Gate 2,
    # 22·tan(45°) + 5 m beyond A/G1 (the swing's tangent length and the straight after it)
    beyond = 22.0 + PUSHBACK_STRAIGHT_M
    np.testing.assert_allclose(push.xy, [[0, 0], [0, 50], [-beyond, 50]], atol=1e-3)
    assert push.end_theta == pytest.approx(0.0, abs=1e-6)  # east
    np.testing.assert_allclose(route.taxi_xy[0], [-beyond, 50], atol=1e-3)
    assert route.taxi_nodes == ["P", "E", "G2"]
    assert route.nodes == ["G1", "P", "E", "G2"]
    # the taxi part keeps the turn rules and its reference starts facing the way the tug left it
    assert route_violations(RoutePlanner(apron, 25.0, 120.0).net, route.taxi_nodes, 25.0, 120.0) == []
    ref = route.reference(3.0)
    assert float(ref.sample(0.0).theta) == pytest.approx(push.end_theta, abs=1e-9)
    # the tug's path is a fillet path of the pushback radius that starts along the parked heading reversed
    path = build_reference(push.xy, push.turn_radius_m, 1.0)
    assert float(path.sample(0.0).theta) == pytest.approx(heading_to_theta(0.0), abs=1e-9)  # moving north
    assert route.length_m == pytest.approx(50 + beyond + beyond + 150 + 60)


def test_the_plan_json_lists_the_pushback(apron):
    route = RoutePlanner(apron, 25.0, 120.0, pushback_radius_m=22.0).plan("Gate 1", "Gate 2")
    d = json.loads(json.dumps(route.to_dict()))
    assert [m["kind"] for m in d["manoeuvres"]] == ["pushback"]
    m = d["manoeuvres"][0]
    assert m["nodes"] == ["G1", "P"] and m["start_heading_deg"] == pytest.approx(180.0)
    assert m["end_heading_deg"] == pytest.approx(90.0)
    assert d["start_heading_deg"] == pytest.approx(180.0) and d["goal_heading_deg"] == pytest.approx(180.0)
    assert "pushback from Gate 1 to A/G1" in m["text"]


def test_a_stand_facing_its_exit_leaves_forward_with_its_heading(apron):
    route = RoutePlanner(apron, 25.0, 120.0).plan("Gate 3", "Gate 2")
    assert route.manoeuvres == []
    assert route.start_theta == pytest.approx(heading_to_theta(0.0))
    assert float(route.reference(3.0).sample(0.0).theta) == pytest.approx(math.pi / 2)


def test_a_goal_stand_is_parked_nose_in_or_towed_in(apron):
    planner = RoutePlanner(apron, 25.0, 120.0)
    nose_in = planner.plan("Gate 3", "Gate 2")  # arrives southbound at a stand parked facing 180°
    assert nose_in.goal_theta == pytest.approx(heading_to_theta(180.0))
    assert [m.kind for m in nose_in.manoeuvres] == []
    ref = nose_in.reference(3.0)
    end = float(ref.sample(ref.duration).theta)
    assert end % (2 * math.pi) == pytest.approx(heading_to_theta(180.0) % (2 * math.pi))
    # Gate 3 faces north, towards its only entry: taxiing in would park it tail to the wall
    towed = planner.plan("Gate 2", "Gate 3")
    assert [m.kind for m in towed.manoeuvres] == ["pushback", "tow_in"]
    tow = towed.manoeuvres[-1]
    assert tow.nodes == ("Q", "G3") and tow.end_theta == pytest.approx(heading_to_theta(0.0))
    assert towed.taxi_nodes[-1] == "Q"


def test_a_parked_heading_at_an_angle_to_the_spur_is_joined_by_a_fillet(make_airport):
    # A hangar parked facing 60° true whose spur to J runs north-east at 30°, and a taxiway on from J
    # to the north-west (300°): the reference rolls out along 60° and turns onto the spur with radius
    # q, from a corner λ = q·tan(Δ/2) ahead.
    def bearing(deg, dist):
        return dist * math.sin(math.radians(deg)), dist * math.cos(math.radians(deg))

    j = bearing(30, 100)
    pts = {"H": (0, 0), "J": j, "K": tuple(np.add(j, bearing(300, 150)))}
    ap = make_airport(pts, [("H", "J"), ("J", "K")], kinds={"H": NodeKind.HANGAR})
    ap.nodes["H"] = dataclasses.replace(ap.nodes["H"], heading_deg=60.0)
    route = RoutePlanner(ap, 12.0, 120.0).plan("H", "K")
    assert route.manoeuvres == [] and route.start_theta == pytest.approx(heading_to_theta(60.0))
    ref = route.reference(3.0)
    assert float(ref.sample(0.0).theta) == pytest.approx(heading_to_theta(60.0), abs=1e-9)
    corner = route.taxi_xy[1]
    lam = float(np.linalg.norm(corner))
    turn = abs(math.remainder(math.atan2(*(pts["J"] - corner)[::-1]) - heading_to_theta(60.0), 2 * math.pi))
    assert lam == pytest.approx(12.0 * math.tan(turn / 2), rel=1e-6)
    # facing more than 90° away from every exit: no forward start, a pushback
    ap.nodes["H"] = dataclasses.replace(ap.nodes["H"], heading_deg=200.0)
    back = RoutePlanner(ap, 12.0, 120.0).plan("H", "K")
    assert [m.kind for m in back.manoeuvres] == ["pushback"]


def test_a_marked_pushback_route_is_followed_to_the_pushback_point(make_airport):
    # Gate S (no heading in the data) on a pushback route S → M → P, P on taxiway W–E: the source
    # marks the route, so the aircraft is pushed along it (parked nose-in: facing away from M).
    pts = {"S": (0, 0), "M": (0, 40), "P": (0, 80), "W": (-200, 80), "E": (200, 80), "G": (200, 300)}
    pb = {"pushback": True, "taxiway": "S"}
    ap = make_airport(pts, [("S", "M", pb), ("M", "P", pb), ("W", "P"), ("P", "E"), ("E", "G")],
                      kinds={"S": NodeKind.GATE})
    route = RoutePlanner(ap, 12.0, 120.0).plan("S", "G")
    push = route.pushback
    assert push.nodes == ("S", "M", "P") and "marks its pushback route" in push.reason
    assert route.start_theta == pytest.approx(heading_to_theta(180.0))  # facing away from the route
    assert push.end_theta == pytest.approx(0.0, abs=1e-9)  # east, towards G
    assert route.taxi_nodes[:2] == ["P", "E"]


def test_the_route_plot_draws_the_pushback(apron, tmp_path):
    from taxitest.plotting.airport_plots import save_route_plot

    route = RoutePlanner(apron, 25.0, 120.0, pushback_radius_m=22.0).plan("Gate 1", "Gate 2")
    out = save_route_plot(apron, route, tmp_path / "route.png")
    assert out.stat().st_size > 10_000


def test_a_stand_that_can_neither_roll_out_nor_be_pushed_back_is_pivoted(make_airport):
    # Parked facing west, its only spur to the south-east, and the taxiway leading on to the south: rolling
    # out needs a 128° turn from rest, a pushback a 150° tail swing. The tug turns it where it stands.
    ap = make_airport({"H": (-17.0, 78.0), "J": (0.0, 55.0), "K": (0.0, 0.0), "L": (0.0, -60.0)},
                      [("H", "J"), ("J", "K"), ("K", "L")], kinds={"H": NodeKind.HANGAR})
    ap.nodes["H"] = dataclasses.replace(ap.nodes["H"], heading_deg=270.0)
    route = RoutePlanner(ap, 12.0, 120.0).plan("H", "L")
    assert [m.kind for m in route.manoeuvres] == ["pivot"]
    pivot = route.manoeuvres[0]
    assert pivot.start_theta == pytest.approx(heading_to_theta(270.0))
    assert pivot.end_theta == pytest.approx(math.atan2(55.0 - 78.0, 17.0))
    assert route.start_theta is None and route.nodes == ["H", "J", "K", "L"]  # the run starts after the pivot
    assert "not simulated" in str(pivot)
    assert route.to_dict()["manoeuvres"][0]["kind"] == "pivot"


def test_a_stand_facing_a_spur_too_short_for_its_turn_is_towed_out(make_airport):
    # Parked facing south down an 11 m spur that ends in a 90° turn: q·tan(45°) = 12 m does not fit, a
    # pushback would push away from the spur, a pivot changes nothing; a tug tows it to the junction.
    ap = make_airport({"H": (0.0, 0.0), "J": (0.0, -11.0), "K": (100.0, -11.0)}, [("H", "J"), ("J", "K")],
                      kinds={"H": NodeKind.HANGAR})
    ap.nodes["H"] = dataclasses.replace(ap.nodes["H"], heading_deg=180.0)
    route = RoutePlanner(ap, 12.0, 120.0).plan("H", "K")
    assert [m.kind for m in route.manoeuvres] == ["tow_out"]
    tow = route.manoeuvres[0]
    assert tow.nodes == ("H", "J") and tow.end_theta == pytest.approx(0.0, abs=1e-6)
    assert route.taxi_nodes == ["J", "K"] and route.start_theta is None
    assert "not simulated" in str(tow)
