"""Calibration on real JSBSim: the fitted c172p numbers match the measured facts, and the descriptor round-trips."""

import math

import pytest

from taxitest.aircraft import load_aircraft
from taxitest.calibration import calibrate, descriptor_text
from taxitest.plants.jsbsim_plant import JsbsimConfig


@pytest.fixture(scope="module")
def c172p_calibration():
    ac = load_aircraft("c172p")
    return ac, calibrate(ac)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_c172p_fit_matches_the_measured_facts(c172p_calibration):
    _, cal = c172p_calibration
    assert cal.mass_kg == pytest.approx(853, rel=0.01)
    assert cal.resistance[0] == pytest.approx(0.02 * 9.80665, rel=0.1)  # rolling friction μ = 0.02
    lbf_per_mps2 = cal.mass_kg / 4.4482216
    assert cal.thrust_accel[0] * lbf_per_mps2 == pytest.approx(43, rel=0.1)  # static thrust at idle
    assert cal.thrust_accel[-1] * lbf_per_mps2 == pytest.approx(469, rel=0.05)  # at full throttle
    assert cal.brake_decel[-1] == pytest.approx(3.39, rel=0.1)
    assert 0.0 < cal.understeer < 0.01
    assert cal.spool_s == pytest.approx(1.4, abs=0.3)
    w_expected = 3.0 * math.tan(math.radians(10.0)) / (1.65 + cal.understeer * 9.0)
    assert cal.model["max_yaw_rate"] == pytest.approx(w_expected, rel=1e-3)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_descriptor_text_round_trips_and_keeps_the_head(c172p_calibration, tmp_path):
    ac, cal = c172p_calibration
    cfg = JsbsimConfig.from_dict(ac.jsbsim, "c172p")
    original = ac.path.read_text()
    text = descriptor_text(original, cal, cfg)
    assert text.split("\n[model]")[0] == original.split("\n[model]")[0]
    path = tmp_path / "c172p.toml"
    path.write_text(text)
    again = load_aircraft(str(path))
    assert again.routing == ac.routing and again.name == ac.name
    assert again.model.friction == cal.model["friction"]
    new_cfg = JsbsimConfig.from_dict(again.jsbsim, str(path))
    assert new_cfg.understeer == pytest.approx(cal.understeer, abs=1e-5)
    assert new_cfg.thrust.ys[-1] == pytest.approx(cal.thrust_accel[-1], rel=1e-3)
