"""The pushback tug on real JSBSim: the project's aircraft copies carry the tug's external force, and
the 737 at a gate parked facing away from its only exit is pushed back tail first (brakes off,
engines idle) and then taxis to a stand nose-in, safely, from the stand's own heading."""

from pathlib import Path

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.experiment import run_scenario
from taxitest.plants.jsbsim_plant import open_fdm
from taxitest.plants.tug import SPEED_LIMIT
from taxitest.recorder import read_log
from taxitest.scenario import load_scenario

pytestmark = pytest.mark.jsbsim
FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "pushback_apron.geojson"


@pytest.mark.parametrize("model", ["c172p", "737"])
def test_the_aircraft_copies_have_a_tug_force_at_the_nose_gear(model):
    fdm = open_fdm(model, 1.0 / 120.0)  # the project's copy, found as taxitest.aircraft.jsbsim_model_root says
    pm = fdm.get_property_manager()
    for axis in ("magnitude", "x", "y", "z"):
        assert pm.hasNode(f"external_reactions/tug/{axis}")
    fdm["external_reactions/tug/magnitude"] = 123.0
    assert fdm["external_reactions/tug/magnitude"] == pytest.approx(123.0)


def _scenario(tmp_path, aircraft):
    path = tmp_path / f"{aircraft}.toml"
    path.write_text(
        f'name = "pushback_{aircraft}"\nairport = "{FIXTURE}"\naircraft = "{aircraft}"\n'
        '[route]\nfrom = "Gate 1"\nto = "Gate 2"\nspeed = 3.0\n'
        '[controller]\ntype = "mpc_cbf"\nrate_hz = 10.0\nw = 8.0\nhorizon = 20\n'
        '[plant]\ntype = "jsbsim"\nrate_hz = 120.0\n'
    )
    return load_scenario(path)


@pytest.mark.slow
@pytest.mark.parametrize("aircraft", ["737", "c172p"])
def test_pushed_back_tail_first_then_taxis_to_the_stand_safely(tmp_path, aircraft):
    scenario = _scenario(tmp_path, aircraft)
    result = run_scenario(scenario, tmp_path / "out", progress=False, plots=False)
    m = result.metrics
    assert m["reached_goal"], m["reason"]
    assert m["min_h_ref"] >= 0.0 and m["time_in_violation_s"] == 0.0
    log = read_log(tmp_path / "out" / "log.csv")
    assert log["raw_psi_deg"][0] == pytest.approx(180.0, abs=0.05)  # the log's first heading is the stand's
    phase = np.array(log["phase"])
    assert list(dict.fromkeys(phase)) == ["pushback", "hold", "taxi"]
    towed = phase == "pushback"
    speed = np.array(log["raw_speed"])[towed]  # along the nose
    assert speed.max() < 0.02 and speed.min() < -0.9  # tail first, at the tug's pace
    assert -speed.min() < SPEED_LIMIT + 0.1
    assert np.all(np.array(log["raw_brake_left"])[towed][1:] == 0.0)  # brakes released (row 0: the start hold)
    assert np.all(np.array(log["raw_throttle"])[towed] == 0.0)  # engines at idle
    tug = np.array(log["raw_tug_force_n"])[towed]
    assert tug.min() < 0.0  # pushing backwards
    assert np.max(np.array(log["tracking_error"])[towed]) < 1.0  # the towing law keeps to its path
    held = phase == "hold"
    assert np.all(np.array(log["raw_tug_force_n"])[held] == 0.0)
    heading_at_handover = np.array(log["raw_psi_deg"])[np.argmax(phase == "taxi")]
    assert heading_at_handover == pytest.approx(90.0, abs=2.0)  # facing east along the first taxi leg
    assert load_aircraft(aircraft).input_units == ("m/s²", "rad/s²")
