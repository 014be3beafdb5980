"""Acceptance: a gate whose name is another node's id, and apt.dat node names, are planned and run
from the named place (tiny source files, imported as a user would, run on the unicycle)."""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from taxitest.airport.geojson_file import read_geojson
from taxitest.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "airport"))
from named_sources import NAMED_APT_DAT, NUMERIC_GROUNDNET  # noqa: E402

SCENARIO = """name = "{name}"
airport = "{airport}"
aircraft = "unicycle"

[route]
from = "{start}"
to = "{goal}"
speed = 3.0
stop_at_end = true
decel = 0.3

[model]
force_min = -3.0
force_max = 3.0

[controller]
type = "mpc_cbf"

[plant]
type = "unicycle"
rate_hz = 100.0
"""


GOAL_TOLERANCE_M = 3.0 + 0.5  # the scenario's goal_tolerance (default 3 m) and the stopping margin


def imported(tmp_path, source_name, text, capsys):
    source = tmp_path / source_name
    source.write_text(text)
    out = tmp_path / (source_name.split(".")[0] + ".geojson")
    assert main(["airport", "import", str(source), "--out", str(out)]) == 0
    capsys.readouterr()
    return out


def run(tmp_path, airport_file, start, goal, capsys):
    """Run the scenario; (exit code, log rows as float arrays by column, metrics, stderr)."""
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(SCENARIO.format(name="named", airport=airport_file.name, start=start, goal=goal))
    code = main(["run", str(scenario), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    with open(tmp_path / "out" / "log.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    log = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "x", "y")}
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    return code, log, metrics, err


@pytest.mark.slow
def test_the_gate_named_like_another_nodes_id_is_where_the_run_starts(tmp_path, capsys):
    path = imported(tmp_path, "KNUM.groundnet.xml", NUMERIC_GROUNDNET, capsys)
    airport = read_geojson(path)
    code, log, metrics, err = run(tmp_path, path, "3", "id:5", capsys)
    assert code == 0 and metrics["reached_goal"] and metrics["time_in_violation_s"] == 0.0
    assert "'3' is taken as stand '3' (id 0); for node 'A#3' (id 3) write 'id:3'" in err
    start = np.array([log["x"][0], log["y"][0]])
    gate, pushback_point, node_3 = airport.xy("0"), airport.xy("8"), airport.xy("3")
    spur = np.linalg.norm(gate - pushback_point)
    assert np.linalg.norm(start - gate) <= spur + 0.5  # at the gate (or at the end of its pushback)
    assert np.linalg.norm(start - node_3) > 150.0  # not at the taxi node whose id is 3
    end = np.array([log["x"][-1], log["y"][-1]])
    assert np.linalg.norm(end - airport.xy("5")) < GOAL_TOLERANCE_M


@pytest.mark.slow
def test_apt_dat_node_names_are_planned_and_run_and_9_is_node_9(tmp_path, capsys):
    path = imported(tmp_path, "KAPT.apt.dat", NAMED_APT_DAT, capsys)
    airport = read_geojson(path)
    code, log, metrics, err = run(tmp_path, path, "Hangar 3", "9", capsys)
    assert code == 0 and metrics["reached_goal"]
    assert metrics["route_nodes"] == ["Hangar 3", "Apron", "Ramp Alpha"]
    assert "'9' is taken as node 'Ramp Alpha' (id 9); for runway end 09 write 'RWY 09'" in err
    start, end = (np.array([log["x"][k], log["y"][k]]) for k in (0, -1))
    assert np.linalg.norm(start - airport.xy("R1")) < 0.5
    assert np.linalg.norm(end - airport.xy("9")) < GOAL_TOLERANCE_M
    assert np.linalg.norm(end - airport.xy("0")) > 500.0  # not runway end 09


@pytest.mark.parametrize("start,goal", [("Apron", "Alpha East"), ("Alpha West", "Apron")])
def test_unique_apt_dat_names_are_planned(tmp_path, capsys, start, goal):
    path = imported(tmp_path, "KAPT.apt.dat", NAMED_APT_DAT, capsys)
    assert main(["plan", str(path), "--from", start, "--to", goal, "--json"]) == 0
    captured = capsys.readouterr()
    route = json.loads(captured.out)
    assert route["names"][0] == start and route["names"][-1] == goal and captured.err == ""
