"""On real data: London Heathrow's FlightGear groundnet (../shared/data/airports/large, imported with the
project's importer into a temporary file). Gate 103 is parked facing 179.85° (nose south, towards
the terminal) and its pushback route runs north to the pushback point on taxiway B: the 737 is
pushed back tail first and then taxis to gate 105 nose-in, on JSBSim and on its own unicycle model."""

import json

import numpy as np
import pytest

from taxitest.airport.geojson_file import write_geojson
from taxitest.airport.loading import import_airport
from taxitest.cli import main
from taxitest.experiment import run_scenario
from taxitest.recorder import read_log
from taxitest.scenario import load_scenario

from prerequisites import shared_path

pytestmark = pytest.mark.shared


@pytest.fixture(scope="module")
def egll(tmp_path_factory):
    """(GeoJSON path, id of gate 103, id of gate 105)."""
    groundnet = shared_path("data", "airports", "large", "EGLL.groundnet.FGMEMBERS-SCENERY-Airports.xml")
    airport = import_airport([groundnet])
    path = tmp_path_factory.mktemp("egll") / "EGLL.geojson"
    write_geojson(airport, path)
    by_name = {n.name.split("#")[0]: n.id for n in airport.stands()}
    return path, by_name["103"], by_name["105"]


def test_plan_json_lists_the_pushback_of_gate_103(egll, capsys):
    path, g103, g105 = egll
    assert main(["plan", str(path), "--from", g103, "--to", g105, "--aircraft", "737", "--json"]) == 0
    route = json.loads(capsys.readouterr().out)
    push = route["manoeuvres"][0]
    assert push["kind"] == "pushback" and push["reason"] == "the source marks its pushback route"
    assert push["start_heading_deg"] == pytest.approx(179.85)
    assert push["names"][-1] == "B/LINK13"  # the groundnet's pushBackRoute of gate 103 (node 521)
    assert route["start_heading_deg"] == pytest.approx(179.85)
    assert route["goal_heading_deg"] == pytest.approx(179.85)  # gate 105 is parked nose south too


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["jsbsim", "unicycle"])
def test_the_737_is_pushed_back_from_gate_103_and_taxis_to_gate_105(egll, tmp_path, plant):
    path, g103, g105 = egll
    rate = 120.0 if plant == "jsbsim" else 100.0
    scenario_path = tmp_path / "egll.toml"
    scenario_path.write_text(
        f'name = "egll_737_pushback_{plant}"\nairport = "{path}"\naircraft = "737"\n'
        f'[route]\nfrom = "{g103}"\nto = "{g105}"\nspeed = 3.0\n'
        '[controller]\ntype = "mpc_cbf"\nrate_hz = 10.0\nw = 8.0\nhorizon = 20\n'
        f'[plant]\ntype = "{plant}"\nrate_hz = {rate}\n'
    )
    result = run_scenario(load_scenario(scenario_path), tmp_path / "out", progress=False, plots=False)
    m = result.metrics
    assert m["reached_goal"], m["reason"]
    assert m["min_h_ref"] >= 0.0 and m["time_in_violation_s"] == 0.0
    log = read_log(tmp_path / "out" / "log.csv")
    assert log["theta"][0] == pytest.approx(np.pi / 2 - np.radians(179.85), abs=1e-3)
    phase = np.array(log["phase"])
    towed = phase == "pushback"
    assert towed.sum() * 0.1 > 100.0  # 116 m of pushback at ≤ 1 m/s
    theta = np.array(log["theta"])
    along = np.array(log["vx"]) * np.cos(theta) + np.array(log["vy"]) * np.sin(theta)
    assert along[towed].max() < 0.02 and along[towed].min() < -0.9
    if plant == "jsbsim":
        assert log["raw_psi_deg"][0] == pytest.approx(179.85, abs=0.05)
