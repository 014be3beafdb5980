"""Attacks on the airport file and the plan command that passed before (the fuzz suite's open findings):
an edge's LineString that is never read, a runway whose two ends are one, and an unbounded turn radius."""

import json
import math

import pytest

from taxitest.cli import main
from taxitest.resources import bundled_folder

ROUTE = ("--from", "Purdue University Hangar 1", "--to", "RWY 28")


def klaf_doc() -> dict:
    return json.loads((bundled_folder("airports") / "KLAF.geojson").read_text())


def write(tmp_path, doc) -> str:
    path = tmp_path / "KLAF.geojson"
    path.write_text(json.dumps(doc))  # NaN and inf are written as JSON's NaN / Infinity, which json reads back
    return str(path)


def one_error(capsys, *argv) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if not ln.startswith("taxitest: warning:")]
    assert len(lines) == 1 and lines[0].startswith("taxitest: error: ") and "Traceback" not in err, err
    return lines[0].removeprefix("taxitest: error: ")


def edges(doc):
    return [f for f in doc["features"] if f["properties"]["feature"] == "edge"]


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e300, -1e30, 500.0, True, "x", None])
def test_an_edge_line_with_a_coordinate_that_is_not_a_position_is_refused(tmp_path, capsys, value):
    doc = klaf_doc()
    edge = edges(doc)[7]
    edge["geometry"]["coordinates"][1][0] = value
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    a, b = edge["properties"]["a"], edge["properties"]["b"]
    assert message.startswith(f"KLAF.geojson: feature {doc['features'].index(edge)} (edge):"), message
    assert "coordinates" in message and (a in message or "[lon, lat]" in message)
    assert b is not None


def test_an_edge_line_that_does_not_end_at_its_nodes_is_refused(tmp_path, capsys):
    doc = klaf_doc()
    edge = edges(doc)[3]
    lon, lat = edge["geometry"]["coordinates"][0]
    edge["geometry"]["coordinates"][0] = [lon, lat + 0.001]  # 111 m north of node a
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    a = edge["properties"]["a"]
    assert f"starts 111 m from its node {a!r}" in message, message


@pytest.mark.parametrize("geometry", [{"type": "Point", "coordinates": [0.0, 0.0]}, {"type": "LineString"},
                                      {"type": "LineString", "coordinates": [[-86.93, 40.41]]}])
def test_an_edge_without_a_line_between_two_positions_is_refused(tmp_path, capsys, geometry):
    doc = klaf_doc()
    edges(doc)[0]["geometry"] = geometry
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    assert "geometry must be a LineString" in message


def test_an_edge_line_with_a_bend_is_refused_not_straightened(tmp_path, capsys):
    doc = klaf_doc()
    coords = edges(doc)[5]["geometry"]["coordinates"]
    mid = [(coords[0][0] + coords[1][0]) / 2 + 0.0005, (coords[0][1] + coords[1][1]) / 2]
    coords.insert(1, mid)
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    assert "3 positions" in message and "straight" in message


def test_the_shipped_airport_still_loads():
    from taxitest.airport import load_airport

    assert len(load_airport("KLAF").edges) == 172


@pytest.mark.parametrize("ident", ["10", "28"])
def test_a_runway_whose_two_ends_have_one_ident_is_refused(tmp_path, capsys, ident):
    doc = klaf_doc()
    rw = next(f for f in doc["features"] if f["properties"].get("name") == "10/28")
    for end in rw["properties"]["ends"]:
        end["ident"] = ident
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    assert message.startswith("KLAF.geojson: runway '10/28': both ends are called"), message


def test_a_runway_whose_ends_are_the_same_node_is_refused(tmp_path, capsys):
    doc = klaf_doc()
    rw = next(f for f in doc["features"] if f["properties"]["feature"] == "runway")
    ends = rw["properties"]["ends"]
    ends[1]["node"] = ends[0]["node"]
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    assert "both ends are node" in message, message


def test_a_runway_end_without_an_ident_is_refused(tmp_path, capsys):
    doc = klaf_doc()
    rw = next(f for f in doc["features"] if f["properties"]["feature"] == "runway")
    rw["properties"]["ends"][0]["ident"] = " "
    message = one_error(capsys, "plan", write(tmp_path, doc), *ROUTE)
    assert "has no ident" in message, message


@pytest.mark.parametrize("radius", ["inf", "1e300", "nan", "-5", "0", "0.1", "1001"])
def test_plan_turn_radius_is_finite_and_within_the_scenario_bounds(capsys, radius):
    message = one_error(capsys, "plan", "KLAF", *ROUTE, "--turn-radius", radius, "--max-turn", "120")
    assert message.startswith(f"--turn-radius {float(radius):g}: "), message
    assert "expected a radius from 0.5 to 1000 m" in message


@pytest.mark.parametrize("turn", ["inf", "nan", "-1", "180", "1e300"])
def test_plan_max_turn_is_finite_and_within_the_scenario_bounds(capsys, turn):
    message = one_error(capsys, "plan", "KLAF", *ROUTE, "--turn-radius", "5", "--max-turn", turn)
    assert message.startswith(f"--max-turn {float(turn):g}: "), message
    assert "expected a turn from 0 to 179°" in message


def test_plan_with_valid_manual_limits_still_plans(capsys):
    assert main(["plan", "KLAF", *ROUTE, "--turn-radius", "5", "--max-turn", "120"]) == 0
    out, err = capsys.readouterr()
    assert "route " in out and "q = 5 m, max turn 120°" in out and not err
