"""Route planning: the turn-feasible route against the shortest undirected path, runway rules,
and bad input."""

import itertools
import math

import numpy as np
import pytest

from taxitest.errors import InputError
from taxitest.reference import build_reference
from taxitest.routing import RoutePlanner, plan_route, route_violations


def test_sharp_turn_makes_the_planner_go_around(sharp_turn_airport):
    route = plan_route(sharp_turn_airport, "S", "G", (12.0, 120.0))
    assert route.nodes == ["S", "A", "B", "C", "G"]
    assert route.length_m == pytest.approx(100 + 2 * math.hypot(60, 40) + math.hypot(90, 60))
    assert max(route.turn_angles_deg) <= 120
    assert route.undirected_nodes == ["S", "A", "G"]
    assert route.undirected_length_m == pytest.approx(100 + math.hypot(70, 40))
    assert "not taxiable: a 150° turn at A > 120° limit" in route.why


def test_small_radius_and_large_limit_take_the_short_path(sharp_turn_airport):
    route = plan_route(sharp_turn_airport, "S", "G", (2.0, 160.0))
    assert route.nodes == ["S", "A", "G"] and route.why == ""
    assert route.turn_angles_deg == pytest.approx([180 - math.degrees(math.atan2(40, 70))])


def test_too_large_radius_for_the_legs_is_unreachable_and_names_both_ends(sharp_turn_airport):
    # 90° turns at B and C need q·tan(45°) = q of the 72 m leg B–C each: q = 40 leaves no route.
    expected = r"no feasible route from 'S' to 'G': no sequence of turns within 120° at radius 40 m"
    with pytest.raises(InputError, match=expected):
        plan_route(sharp_turn_airport, "S", "G", (40.0, 120.0))


def test_shared_leg_must_hold_both_fillets(make_airport):
    # S→A→B→G zigzags with two 90° turns on the 20 m leg A→B; S→D→G is 234 m.
    pts = {"S": (0, 0), "A": (100, 0), "B": (100, 20), "G": (200, 20), "D": (50, 60)}
    ap = make_airport(pts, [("S", "A"), ("A", "B"), ("B", "G"), ("S", "D"), ("D", "G")])
    wide = plan_route(ap, "S", "G", (12.0, 120.0))  # needs 24 m of the 20 m leg
    assert wide.nodes == ["S", "D", "G"]
    assert "need 24.0 m of the 20.0 m leg A→B" in wide.why
    tight = plan_route(ap, "S", "G", (9.9, 120.0))  # 19.8 m: fits
    assert tight.nodes == ["S", "A", "B", "G"] and tight.length_m == pytest.approx(220)
    build_reference(tight.xy, tight.turn_radius_m, 3.0)


def test_one_way_edges_are_respected(make_airport):
    pts = {"S": (0, 0), "A": (100, 0), "G": (200, 0), "B": (100, 80)}
    ap = make_airport(pts, [("S", "A"), ("G", "A", {"one_way": True}), ("S", "B"), ("B", "G")])
    route = plan_route(ap, "S", "G", (5.0, 120.0))
    assert route.nodes == ["S", "B", "G"]
    assert "one-way" in route.why
    assert plan_route(ap, "G", "S", (5.0, 120.0)).nodes == ["G", "A", "S"]


def test_runway_end_goal_lines_up_without_a_u_turn(runway_airport):
    planner = RoutePlanner(runway_airport, 12.0, 120.0)
    to_09 = planner.plan("Hangar 1", "09")
    # Along the runway from M would arrive at the 09 threshold heading west: lining up needs a U-turn.
    assert to_09.nodes == ["P", "J", "W", "R0"]
    assert to_09.undirected_nodes == ["P", "J", "M", "R1", "R0"]
    assert "lining up needs a U-turn" in to_09.why
    to_27 = planner.plan("hangar 1", "RWY 27")
    assert to_27.nodes == ["P", "J", "E", "R4"]
    back = planner.plan("runway 09", "P")
    assert back.nodes[0] == "R0" and back.nodes[-1] == "P"
    for r in (to_09, to_27, back):
        assert max(r.turn_angles_deg) <= 120
        build_reference(r.xy, r.turn_radius_m, 3.0)


def test_route_does_not_run_along_another_runway(make_airport):
    # The short way from S to G runs along runway 18/36 (x = 0); the taxiway detour is longer.
    pts = {"S": (-100, 100), "N": (0, 100), "C": (0, 0), "G": (-100, 0), "T1": (-220, 100), "T2": (-220, 0)}
    rw = {"runway": "18/36"}
    ap = make_airport(pts, [("S", "N"), ("N", "C", rw), ("C", "G"), ("S", "T1"), ("T1", "T2"), ("T2", "G")],
                      runways=[("18/36", (0, 200), (0, -200))])
    planner = RoutePlanner(ap, 5.0, 120.0)
    detour = planner.plan("S", "G")
    assert detour.nodes == ["S", "T1", "T2", "G"] and detour.length_m == pytest.approx(340)
    assert "runs along runway 18/36" in detour.why
    assert planner.plan("S", "G", allow_runways={"18/36"}).nodes == ["S", "N", "C", "G"]
    assert planner.plan("S", "G").nodes == ["S", "T1", "T2", "G"]  # the query before did not change the planner


def test_a_runway_crossing_is_not_running_along_it(make_airport):
    pts = {"S": (-100, 0), "X": (0, 0), "G": (100, 0), "R1": (0, 300), "R2": (0, -300)}
    rw = {"runway": "18/36"}
    ap = make_airport(pts, [("S", "X", rw), ("X", "G", rw), ("R1", "X", rw), ("X", "R2", rw)],
                      runways=[("18/36", (0, 300), (0, -300))])
    assert plan_route(ap, "S", "G", (5.0, 120.0)).nodes == ["S", "X", "G"]


def test_bad_names_raise_input_errors(runway_airport):
    planner = RoutePlanner(runway_airport, 12.0, 120.0)
    with pytest.raises(InputError, match="no node named 'Hangar 9'"):
        planner.plan("Hangar 9", "09")
    with pytest.raises(InputError, match="same node"):
        planner.plan("RWY 09", "09")
    with pytest.raises(InputError, match="turn radius"):
        RoutePlanner(runway_airport, 0.0, 120.0)


def test_route_json_has_the_required_keys(sharp_turn_airport):
    d = plan_route(sharp_turn_airport, "S", "G", (12.0, 120.0)).to_dict()
    for key in ("nodes", "length_m", "turn_angles_deg", "turn_radius_m", "names", "undirected_nodes",
                "undirected_length_m", "why"):
        assert key in d
    assert d["same_as_undirected"] is False


def _brute_force_shortest(ap, start, goal, q, max_turn, max_edges):
    """Shortest feasible walk of at most max_edges edges by enumeration (independent of the graph)."""
    from taxitest.routing import directed_edges

    net = directed_edges(ap)
    succ = {}
    for a, b in zip(net.frm, net.to):
        succ.setdefault(net.ids[a], []).append(net.ids[b])
    best = (math.inf, None)

    def walk(path, length):
        nonlocal best
        if length >= best[0]:
            return
        if route_violations(net, path, q, max_turn):
            return
        if path[-1] == goal:
            best = (length, list(path))
            return
        if len(path) > max_edges:
            return
        for w in succ.get(path[-1], []):
            step = float(np.linalg.norm(ap.xy(w) - ap.xy(path[-1])))
            walk(path + [w], length + step)

    walk([start], 0.0)
    return best


@pytest.mark.parametrize("q", [3.0, 8.0, 15.0, 25.0])
def test_planner_matches_brute_force_on_an_irregular_grid(make_airport, q):
    rng = np.random.default_rng(7)
    pts = {f"n{i}{j}": (60 * i + rng.uniform(-15, 15), 60 * j + rng.uniform(-15, 15))
           for i, j in itertools.product(range(3), range(3))}
    edges = [(f"n{i}{j}", f"n{i + 1}{j}") for i in range(2) for j in range(3)]
    edges += [(f"n{i}{j}", f"n{i}{j + 1}") for i in range(3) for j in range(2)]
    edges += [("n00", "n11"), ("n11", "n22"), ("n20", "n11")]
    ap = make_airport(pts, edges)
    planner = RoutePlanner(ap, q, 100.0)
    for start, goal in [("n00", "n22"), ("n20", "n02"), ("n01", "n21"), ("n10", "n12")]:
        brute_len, brute_path = _brute_force_shortest(ap, start, goal, q, 100.0, max_edges=8)
        try:
            route = planner.plan(start, goal)
        except InputError:
            assert brute_path is None
            continue
        assert route_violations(planner.net, route.nodes, q, 100.0) == []
        build_reference(route.xy, q, 3.0)
        if len(route.nodes) - 1 <= 8:
            assert route.length_m == pytest.approx(brute_len)
        else:
            assert brute_path is None or brute_len >= route.length_m - 1e-9
