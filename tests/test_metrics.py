"""Metrics from a log with known answers; the verdict is strict about missing and non-finite values."""

import math

import pytest

from taxitest.metrics import compute_metrics, is_safe

OUTCOME = {"status": "reached_goal", "stopped_at": 0.3, "time_to_goal": 0.3, "wall_s": 0.03}


def _log(h_ref, h_obs=None, violation=None):
    n = len(h_ref)
    log = {
        "t": [0.1 * i for i in range(n)],
        "cross_track": [0.0] * n,
        "tracking_error": [0.0] * n,
        "h_ref_min_hold": list(h_ref),
        "violation_s": violation if violation is not None else [0.0] * n,
    }
    if h_obs is not None:
        log["h_obs_min_hold"] = list(h_obs)
    return log


def test_known_answers():
    log = {
        "t": [0.0, 0.1, 0.2, 0.3],
        "cross_track": [0.0, 3.0, -4.0, 0.0],
        "tracking_error": [1.0, 1.0, 1.0, 1.0],
        "h_ref_min_hold": [32.0, 27.5, 24.0, -1.0],
        "h_obs_min_hold": [math.nan] * 4,
        "violation_s": [0.0, 0.0, 0.0, 0.05],
        "solve_ms": [1.0, 2.0, 3.0, 4.0],
        "feasible": [1.0, 1.0, 0.0, 1.0],
        "active": ["", "ref", "", "ref obstacle1"],
        "u_F": [1.0, 1.0, 1.0, 1.0],
        "u_tau": [0.0, 2.0, 0.0, 0.0],
    }
    m = compute_metrics(log, OUTCOME, 0.1, obstacles=0)
    assert m["reached_goal"] and m["time_to_goal_s"] == 0.3
    assert math.isclose(m["rms_cross_track_m"], math.sqrt(25 / 4))
    assert m["max_cross_track_m"] == 4.0
    assert m["min_h_ref"] == -1.0 and m["min_h_obs"] is None and m["obstacles"] == 0
    assert m["time_in_violation_s"] == 0.05
    assert m["solve_ms_median"] == 2.5 and m["solve_ms_max"] == 4.0
    assert m["infeasible_steps"] == 1 and m["cbf_active_steps"] == 2
    assert math.isclose(m["control_effort_force"], 0.4) and math.isclose(m["control_effort_torque"], 0.4)
    assert math.isclose(m["real_time_factor"], 10.0)
    assert not is_safe(m) and m["safe"] is False


def test_a_clean_run_is_safe():
    m = compute_metrics(_log([30.0, 29.0], [5.0, 4.0]), OUTCOME, 0.1, obstacles=2)
    assert m["safe"] and is_safe(m) and m["min_h_obs"] == 4.0 and m["nonfinite_barrier_steps"] == 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_nan_or_infinite_h_ref_is_unsafe(bad):
    m = compute_metrics(_log([30.0, bad, 29.0]), OUTCOME, 0.1, obstacles=0)
    assert m["nonfinite_barrier_steps"] == 1 and not m["safe"] and not is_safe(m)
    assert m["min_h_ref"] == 29.0  # the finite values still show; the count says what is missing


def test_a_missing_h_obs_with_obstacles_is_unsafe():
    # the monitor's NaN (e.g. from a NaN safe distance) is an empty cell: never "no obstacles"
    m = compute_metrics(_log([30.0, 30.0], [math.nan, math.nan]), OUTCOME, 0.1, obstacles=1)
    assert m["min_h_obs"] is None and m["nonfinite_barrier_steps"] == 2 and not m["safe"]
    m = compute_metrics(_log([30.0, 30.0]), OUTCOME, 0.1, obstacles=1)  # no column at all
    assert not m["safe"]


def test_no_obstacles_is_stated_not_inferred():
    m = compute_metrics(_log([30.0, 30.0], [math.nan, math.nan]), OUTCOME, 0.1, obstacles=0)
    assert m["obstacles"] == 0 and m["min_h_obs"] is None and m["safe"]


def test_an_empty_or_missing_record_is_not_safe():
    assert not compute_metrics({}, OUTCOME, 0.1, obstacles=0)["safe"]
    assert not compute_metrics(_log([]), OUTCOME, 0.1, obstacles=0)["safe"]


@pytest.mark.parametrize("change", [
    {"min_h_ref": None}, {"min_h_ref": math.nan}, {"min_h_ref": -0.1}, {"min_h_ref": True},
    {"obstacles": None}, {"min_h_obs": None}, {"min_h_obs": -1.0}, {"min_h_obs": math.nan},
    {"nonfinite_barrier_steps": 1}, {"nonfinite_barrier_steps": None}, {"time_in_violation_s": 0.01},
    {"time_in_violation_s": math.nan}, {"status": "non_finite"}, {"status": "io_error"},
])
def test_is_safe_refuses_anything_missing_or_bad(change):
    good = {"min_h_ref": 1.0, "min_h_obs": 1.0, "obstacles": 1, "nonfinite_barrier_steps": 0,
            "time_in_violation_s": 0.0, "status": "reached_goal"}
    assert is_safe(good)
    assert not is_safe({**good, **change})
