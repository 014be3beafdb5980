"""Closed loop on real JSBSim: MPC-CBF drives the c172p and the 737 on KLAF; a diverging plant stops the run.

The scenario runs take ~15 s each on this machine (about 15x real time); the divergence run ~1 s.
"""

from pathlib import Path

import numpy as np
import pytest

from taxitest.experiment import run_scenario
from taxitest.interfaces import ControlInfo
from taxitest.recorder import CsvRecorder, read_log
from taxitest.runner import Loop
from taxitest.scenario.build import build_parts, build_plant
from taxitest.scenario.schema import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "jsbsim"

pytestmark = [pytest.mark.slow, pytest.mark.jsbsim]


def _used(log: dict, column: str) -> bool:
    return bool(np.any(np.abs(np.asarray(log[column], float)) > 1e-3))


@pytest.mark.parametrize("name", ["klaf_c172p_mpc_crosswind_obstacles", "klaf_737_to_runway"])
def test_mpc_cbf_drives_the_aircraft_to_the_hold_point_safely(tmp_path, name):
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    result = run_scenario(scenario, tmp_path, progress=False, plots=False)
    m = result.metrics
    assert m["reached_goal"], m["reason"]
    assert m["min_h_ref"] >= 0.0
    if scenario.obstacles:
        assert m["min_h_obs"] >= 0.0  # judged with Δ; the controller plans with Δ + obstacle_margin
    assert m["max_cross_track_m"] < 3.0  # the corridor is 8 m; tracking is far better than that
    log = read_log(tmp_path / "log.csv")
    for column in ("raw_throttle", "raw_brake_left", "raw_steer_cmd"):
        assert _used(log, column), f"{column} never used"
    steer = np.asarray(log["raw_steer_cmd"], float)
    assert steer.min() < -0.1 and steer.max() > 0.1  # steered both ways


class FullThrottle:
    """A trivial controller: always the largest forward command, no torque."""

    dt = 0.1

    def make_step(self, t, x):
        return np.array([50.0, 0.0]), ControlInfo(status="full_throttle")


def test_a_diverging_plant_stops_the_run_with_its_status_and_keeps_the_log(tmp_path):
    parts = build_parts(load_scenario(SCENARIOS / "klaf_737_to_runway.toml"))
    plant = build_plant(parts)
    recorder = CsvRecorder(tmp_path / "log.csv")
    loop = Loop(plant=plant, controller=FullThrottle(), monitor=parts.monitor, start=parts.start, duration=120.0,
                goal=np.array([1e6, 1e6]), goal_tolerance=1.0, info=parts.info, on_step=recorder)
    try:
        outcome = loop.run()
    finally:
        recorder.close()
    assert outcome.status == "plant_stopped"
    assert outcome.reason.startswith("overspeed")
    handover = parts.pushback.t_taxi if parts.pushback is not None else 0.0  # Main_Term: towed out first
    assert 5.0 < outcome.stopped_at - handover < 60.0
    log = read_log(tmp_path / "log.csv")
    assert recorder.rows == len(log["t"]) >= int(outcome.stopped_at / FullThrottle.dt)
    assert float(log["t"][-1]) == pytest.approx(outcome.stopped_at, abs=0.11)
    assert max(float(v) for v in log["raw_ground_speed"]) > 25.0  # it really sped up (60 kt = 30.9 m/s)
    assert all(s == "full_throttle" for s in log["status"])
