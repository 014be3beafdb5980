"""Metrics from a log with known answers."""

import math

from taxitest.metrics import compute_metrics, is_safe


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
    m = compute_metrics(log, {"status": "reached_goal", "stopped_at": 0.3, "time_to_goal": 0.3, "wall_s": 0.03}, 0.1)
    assert m["reached_goal"] and m["time_to_goal_s"] == 0.3
    assert math.isclose(m["rms_cross_track_m"], math.sqrt(25 / 4))
    assert m["max_cross_track_m"] == 4.0
    assert m["min_h_ref"] == -1.0 and m["min_h_obs"] is None
    assert m["time_in_violation_s"] == 0.05
    assert m["solve_ms_median"] == 2.5 and m["solve_ms_max"] == 4.0
    assert m["infeasible_steps"] == 1 and m["cbf_active_steps"] == 2
    assert math.isclose(m["control_effort_force"], 0.4) and math.isclose(m["control_effort_torque"], 0.4)
    assert math.isclose(m["real_time_factor"], 10.0)
    assert not is_safe(m)
