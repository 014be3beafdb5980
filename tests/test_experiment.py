"""A whole scenario run, end to end, on a straight stretch of KLAF runway 10/28."""

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from taxitest.experiment import run_scenario
from taxitest.recorder import BASE_COLUMNS, read_log
from taxitest.scenario import load_scenario

# RWY 10 entry node of airports/KLAF.geojson and 150 m down runway 10 (true heading 100°).
RUNWAY_LINE = "[[-1122.8, 174.5], [-975.1, 148.5]]"


def write_scenario(tmp_path, extra: str = "", controller: str = "mpc_cbf") -> str:
    path = tmp_path / "runway.toml"
    path.write_text(
        f'name = "runway"\nairport = "KLAF"\n[route]\nline = {RUNWAY_LINE}\nspeed = 3.0\n'
        f'[controller]\ntype = "{controller}"\n' + extra
    )
    return str(path)


@pytest.fixture(scope="module")
def straight_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    scenario = load_scenario(write_scenario(tmp))
    return run_scenario(scenario, tmp / "out", progress=False)


def test_results_folder_is_complete(straight_run):
    out = straight_run.out_dir
    for name in ("scenario.toml", "log.csv", "metrics.json", "trajectory.png", "barriers.png", "inputs.png"):
        assert (out / name).stat().st_size > 0, name
    log = read_log(out / "log.csv")
    assert all(c in log for c in BASE_COLUMNS)
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("reached_goal", "rms_cross_track_m", "max_cross_track_m", "min_h_ref", "min_h_obs",
                "time_in_violation_s", "time_to_goal_s", "solve_ms_median", "solve_ms_p95", "solve_ms_max",
                "infeasible_steps", "cbf_active_steps"):
        assert key in metrics, key


def test_resolved_scenario_runs_again_unchanged(straight_run):
    text = (straight_run.out_dir / "scenario.toml").read_text()
    data = tomllib.loads(text)
    assert data["controller"]["horizon"] == 20 and data["route"]["turn_radius"] == 5.0
    again = load_scenario(straight_run.out_dir / "scenario.toml")
    assert "taxitest" in data.pop("provenance")  # what produced the run (taxitest.provenance); not an input
    assert again.resolved == data


def test_straight_reference_is_tracked_to_the_goal(straight_run):
    m = straight_run.metrics
    assert m["reached_goal"] and m["min_h_ref"] > 0 and m["time_in_violation_s"] == 0.0
    log = read_log(straight_run.out_dir / "log.csv")
    # the logged rows are one per control step at 10 Hz
    assert np.allclose(np.diff(log["t"]), 0.1)
    # converged: over the last 10 s the aircraft is on the line
    tail = np.asarray(log["t"]) > log["t"][-1] - 10.0
    assert np.max(np.abs(np.asarray(log["cross_track"])[tail])) < 0.05


def test_logged_barrier_matches_its_definition(straight_run):
    log = read_log(straight_run.out_dir / "log.csv")
    err2 = (np.asarray(log["x"]) - log["x_ref"]) ** 2 + (np.asarray(log["y"]) - log["y_ref"]) ** 2
    assert np.allclose(log["h_ref"], 0.5 * (8.0**2 - err2), atol=1e-6)
    assert np.all(np.asarray(log["h_ref_min_hold"]) <= np.asarray(log["h_ref"]) + 1e-9)


def test_a_nan_that_slipped_past_validation_is_still_unsafe(tmp_path):
    # defence in depth: were a NaN safe distance ever to reach the run (the repro, with the
    # obstacle CBF off), the monitor calls it a violation and the run can never look safe
    scenario = load_scenario(write_scenario(tmp_path, "obstacle_cbf = false\n[[obstacles]]\nat_distance = 60.0\n"))
    bad = dataclasses.replace(scenario.obstacles[0], safe_distance=math.nan)
    scenario = dataclasses.replace(scenario, obstacles=(bad,))
    result = run_scenario(scenario, tmp_path / "out", progress=False, plots=False)
    m = result.metrics
    assert result.outcome.status == "non_finite" and not result.ok and m["safe"] is False
    assert m["obstacles"] == 1 and m["nonfinite_barrier_steps"] >= 1 and "not finite" in result.verdict()
    on_disk = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert on_disk["safe"] is False and on_disk["status"] == "non_finite"


def test_metrics_are_those_of_the_log_on_disk(straight_run):
    from taxitest.metrics import compute_metrics

    again = compute_metrics(read_log(straight_run.out_dir / "log.csv"), dataclasses.asdict(straight_run.outcome), 0.1,
                            obstacles=0)
    for key, value in again.items():
        assert straight_run.metrics[key] == value, key


def test_the_result_keeps_the_log_as_written(straight_run):
    """What a command draws after a run (mismatch's figure) is the log the run wrote, without reading it back."""
    on_disk = read_log(straight_run.out_dir / "log.csv")
    assert list(straight_run.log) == list(on_disk)
    def cells(values):  # an empty cell: NaN in a column of numbers, "" in a text column (read_log cannot tell)
        return ["" if isinstance(v, float) and math.isnan(v) else v for v in values]

    for key, column in on_disk.items():
        assert cells(straight_run.log[key]) == cells(column), key


def test_the_plant_is_closed_when_the_run_ends(tmp_path, monkeypatch):
    import taxitest.experiment as experiment

    closed = []
    build_plant = experiment.build_plant

    def counted(parts):
        plant = build_plant(parts)
        plant.close = lambda: closed.append(True)
        return plant

    monkeypatch.setattr(experiment, "build_plant", counted)
    run_scenario(load_scenario(write_scenario(tmp_path), ["duration=1.0"]), tmp_path / "out", progress=False,
                 plots=False)
    assert closed == [True]
