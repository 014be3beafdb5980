"""An obstacle that passes through the aircraft between two plant steps is a violation, not a pass.

At plant.rate_hz = 1 and an obstacle at 99.5 m/s the sampled distances were 60 m and 41 m: the run
exited 0 with "safe": true and min h_obs 793 while the obstacle went straight through the aircraft. The
monitor now judges each plant step over its whole interval: the relative motion of aircraft and obstacle
between two states is a straight line, and its closest approach counts."""

import json
import math

import numpy as np

from taxitest.cli import main
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference
from taxitest.safety_monitor import SafetyMonitor

REF = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)


def test_a_pass_through_between_two_states_is_unsafe():
    crossing = Obstacle("fast", (60.0, 0.0), velocity=(-100.0, 0.0), safe_distance=10.0)  # 60 m ahead, head-on
    monitor = SafetyMonitor(REF, (crossing,), 8.0)
    alone = monitor.judge([0.0], [[0.0, 0.0]])
    assert alone.h_obs_min > 0  # the first state, by itself, is 60 m away
    j = monitor.judge([0.0], [[0.0, 0.0]], trajectory=True, after=(1.0, [3.0, 0.0]))  # next: the obstacle at -40 m
    assert math.isclose(j.h_obs_min, -50.0) and j.unsafe.all()  # closest approach 0 m: ½(0 − 10²)


def test_a_closest_approach_inside_a_step_is_its_value():
    # the obstacle crosses 2 m to the side of the aircraft's path, mid-step
    crossing = Obstacle("side", (5.0, 2.0), velocity=(-10.0, 0.0), safe_distance=1.0)
    monitor = SafetyMonitor(REF, (crossing,), 8.0)
    j = monitor.judge([0.0, 1.0], [[0.0, 0.0], [0.0, 0.0]], trajectory=True, after=(2.0, [0.0, 0.0]))
    # step 0: from 5.4 m to 5.4 m, 2 m at t = 0.5 s; step 1: moving away from 5.4 m
    assert np.allclose(j.h_obs, [0.5 * (2.0**2 - 1.0), 0.5 * (29.0 - 1.0)])
    assert not j.unsafe.any()


def test_samples_that_are_not_a_trajectory_are_judged_one_by_one():
    crossing = Obstacle("fast", (60.0, 0.0), velocity=(-100.0, 0.0), safe_distance=10.0)
    j = SafetyMonitor(REF, (crossing,), 8.0).judge([0.0, 1.0], [[0.0, 0.0], [3.0, 0.0]])
    assert np.allclose(j.h_obs, [0.5 * (60.0**2 - 100.0), 0.5 * (43.0**2 - 100.0)])


def test_without_a_next_state_the_last_step_is_its_state():
    ob = Obstacle("o", (5.0, 0.0), safe_distance=1.0)
    j = SafetyMonitor(REF, (ob,), 8.0).judge([0.0, 1.0], [[0.0, 0.0], [2.0, 0.0]], trajectory=True)
    assert np.allclose(j.h_obs, [0.5 * (9.0 - 1.0), 0.5 * (9.0 - 1.0)])  # step 0 ends 3 m away; step 1 is its state


def test_a_nan_next_state_makes_the_step_unsafe():
    ob = Obstacle("o", (50.0, 0.0), safe_distance=1.0)
    j = SafetyMonitor(REF, (ob,), 8.0).judge([0.0], [[0.0, 0.0]], trajectory=True, after=(1.0, [math.nan, 0.0]))
    assert not j.finite and j.unsafe.all()


TUNNEL = """name = "tunnel"
airport = "KLAF"
duration = 60.0
[route]
line = [[-1122.8, 174.5], [-1024.3, 157.2]]
speed = 3.0
[controller]
rate_hz = 1.0
obstacle_cbf = false
[plant]
rate_hz = 1.0
[[obstacles]]
xy = [-1063.7, 164.1]
velocity = [-98.0, 17.0]
safe_distance = 10.0
[output]
plots = false
"""


def test_a_run_whose_obstacle_tunnels_through_the_aircraft_is_unsafe(tmp_path, capsys):
    path = tmp_path / "tunnel.toml"
    path.write_text(TUNNEL)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["reached_goal"] and not metrics["safe"] and code == 1
    assert metrics["min_h_obs"] < -49.0  # passed within 1.4 m of the aircraft's reference point
    assert metrics["time_in_violation_s"] == 1.0  # the one plant step it happened in
    assert metrics["robustness_m"] < -8.0  # the campaigns' margin agrees: 10 m safe distance, passed within 1.4 m
    assert "unsafe: min h_obs" in capsys.readouterr().out
