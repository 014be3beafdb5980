"""Closed loop with sensors, estimator, actuation and surface: exact settings change nothing (both plants);
noisy GNSS on the unicycle with and without the EKF."""

from pathlib import Path

import numpy as np
import pytest

from taxitest.experiment import run_scenario
from taxitest.recorder import read_log
from taxitest.scenario.schema import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
EXACT_SENSORS = [
    'sensors.type="noisy"', "sensors.gnss_sigma_m=0", "sensors.gnss_latency_s=0", "sensors.gnss_velocity_sigma_m_s=0",
    "sensors.heading_sigma_deg=0", "sensors.yaw_rate_sigma_deg_s=0", "sensors.yaw_rate_bias_deg_s=0",
    "sensors.speed_sigma_m_s=0", "sensors.speed_bias_m_s=0",
]
EVERY_STEP = [f"sensors.{k}={{rate}}" for k in ("gnss_rate_hz", "heading_rate_hz", "yaw_rate_rate_hz", "speed_rate_hz")]
SKIP = {"solve_ms"}  # wall time


def _run(tmp_path, path, overrides, tag):
    scenario = load_scenario(path, overrides)
    result = run_scenario(scenario, tmp_path / tag, progress=False, plots=False)
    return result, read_log(tmp_path / tag / "log.csv")


def _assert_same(a, b):
    assert a.keys() == b.keys() and len(a["t"]) == len(b["t"]) > 10
    for column, values in a.items():
        if column in SKIP:
            continue
        if isinstance(values[0], str):
            assert values == b[column], column
        else:
            assert np.allclose(values, b[column], rtol=0.0, atol=1e-9, equal_nan=True), column


@pytest.mark.slow
@pytest.mark.parametrize(
    "estimator, scenario", [("none", "klaf_mpc_crosswind_obstacles"), ("ekf", "klaf_mpc_obstacles")]
)
def test_exact_sensors_no_delay_and_a_dry_runway_reproduce_the_perfect_run_on_the_unicycle(
    tmp_path, estimator, scenario
):
    """The EKF is exact only where its model is (no crosswind: it does not know the disturbance force)."""
    path = SCENARIOS / f"{scenario}.toml"
    base = ["duration=25.0"]
    rate = 100.0 if estimator == "none" else 5.0  # the EKF is exact at any rate; raw values only when fresh
    exact = base + EXACT_SENSORS + [f'sensors.estimator="{estimator}"'] + [e.format(rate=rate) for e in EVERY_STEP]
    exact += ["actuation.delay_s=0.0", "actuation.force_rate=0.0", "actuation.torque_rate=1e6"]
    _, perfect = _run(tmp_path, path, base, "perfect")
    _, sensed = _run(tmp_path, path, exact, "exact")
    _assert_same(perfect, sensed)
    assert np.array_equal(sensed["x_est"], sensed["x"]) and np.array_equal(sensed["theta_est"], sensed["theta"])


@pytest.mark.slow
@pytest.mark.jsbsim
def test_exact_sensors_no_delay_and_a_dry_runway_reproduce_the_perfect_run_on_jsbsim(tmp_path):
    pytest.importorskip("jsbsim")
    path = SCENARIOS / "jsbsim" / "klaf_c172p_mpc_obstacles.toml"
    base = ["duration=20.0"]
    exact = base + EXACT_SENSORS + ['sensors.estimator="none"'] + [e.format(rate=120.0) for e in EVERY_STEP]
    # rate limits that never bind and a dry patch under the start (the surface code runs, writing dry values)
    exact += [
        "actuation.throttle_rate=1000.0",
        "actuation.brake_rate=1000.0",
        "actuation.steer_rate_deg_s=10000.0",
        'surface.regions=[{name = "dry patch", friction_factor = 1.0, center = [[628.0, 430.0]], radius_m = 50.0}]',
        "loading.payload_kg=0.0",
    ]
    _, perfect = _run(tmp_path, path, base, "perfect")
    _, sensed = _run(tmp_path, path, exact, "exact")
    _assert_same(perfect, sensed)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_on_the_c172p_with_realistic_gnss_the_ekf_keeps_both_conditions_where_raw_measurements_do_not(tmp_path):
    """GNSS 0.5 m, 5 Hz, 100 ms late (seed 0), wet runway, 200 ms command delay, the paper's MPC-CBF, two
    obstacles (README numbers). From Hangar 1's parked heading (270°) raw GNSS alone keeps both conditions
    with seed 0 (min h_ref 2.7 against the EKF's 13.6); with the wet runway and the delay it breaks both."""
    pytest.importorskip("jsbsim")
    raw, _ = _run(tmp_path, SCENARIOS / "sensing" / "klaf_c172p_gnss_wet_delay_raw.toml", [], "raw")
    ekf, log = _run(tmp_path, SCENARIOS / "sensing" / "klaf_c172p_gnss_wet_delay_ekf.toml", [], "ekf")
    assert ekf.metrics["reached_goal"] and ekf.metrics["min_h_ref"] > 0.0 and ekf.metrics["min_h_obs"] > 0.0
    assert raw.metrics["min_h_ref"] < 0.0 and raw.metrics["min_h_obs"] < 0.0
    error = np.hypot(np.subtract(log["x_est"], log["x"]), np.subtract(log["y_est"], log["y"]))
    assert 0.05 < float(np.sqrt(np.mean(error ** 2))) < 0.5  # the estimate is noisy, and better than 0.5 m per axis
