"""A sample that crashes or hangs comes back with its error and what it logged; records judge verdicts
conservatively; a campaign folder is written whole per sample and held by one campaign at a time."""

import faulthandler
import os
import signal
import time
from pathlib import Path

import pytest

import taxitest.campaign.worker as worker
from taxitest.campaign.store import CampaignFolder, judge
from taxitest.errors import InputError

# what a real run's metrics.json holds besides the values each case sets
OK_RUN = {"obstacles": 0, "nonfinite_barrier_steps": 0, "time_in_violation_s": 0.0}

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="samples run in a fork on POSIX only")


def _job(timeout=30.0):
    return worker.Job("0007", {"plant": {"type": "unicycle"}}, "s.toml", timeout)


def test_a_sample_that_crashes_the_interpreter_is_recorded_with_its_log(monkeypatch):
    def crash(job, folder: Path):
        (folder / "log.csv").write_text("t,x\n0.0,1.0\n")
        faulthandler.disable()  # pytest's, inherited by the fork: no dump of the intended crash
        os.kill(os.getpid(), signal.SIGSEGV)

    monkeypatch.setattr(worker, "_execute", crash)
    result = worker.run_job(_job())
    assert result["status"] == "crashed" and "SIGSEGV" in result["error"]
    assert result["files"]["log.csv"] == b"t,x\n0.0,1.0\n" and result["metrics"] is None


def test_a_sample_that_hangs_is_killed_at_its_timeout(monkeypatch):
    children = []

    def hang(job, folder: Path):
        (folder / "log.csv").write_text("t\n0.0\n")
        while True:
            time.sleep(1)

    monkeypatch.setattr(worker, "_execute", hang)
    real_fork = os.fork

    def fork():
        pid = real_fork()
        children.append(pid)
        return pid

    monkeypatch.setattr(worker.os, "fork", fork)
    started = time.monotonic()
    result = worker.run_job(_job(timeout=1.0))
    assert result["status"] == "hung" and "timeout of 1 s" in result["error"]
    assert 1.0 <= time.monotonic() - started < 20.0
    assert result["files"]["log.csv"] == b"t\n0.0\n"
    with pytest.raises(ChildProcessError):  # reaped: no zombie left behind
        os.waitpid(children[0], os.WNOHANG)


def test_an_exception_outside_the_loop_is_an_error_with_its_traceback(monkeypatch):
    def boom(scenario, folder, **options):
        raise RuntimeError("no such thing")

    from taxitest.experiment import run_scenario  # noqa: F401 - the real _execute's imports, then a failing run

    monkeypatch.setattr("taxitest.experiment.run_scenario", boom)
    monkeypatch.setattr("taxitest.scenario.schema.parse_scenario", lambda *a, **k: None)
    result = worker.run_job(_job())
    assert result["status"] == "error" and "RuntimeError: no such thing" in result["error"]
    assert b"Traceback" in result["files"]["error.txt"]


@pytest.mark.parametrize(
    "status, metrics, failure, expected",
    [
        (
            "reached_goal",
            {**OK_RUN, "control_steps": 9, "robustness_m": 0.5, "reached_goal": True, "min_h_ref": 3.0},
            "verdict",
            (False, False),
        ),
        (
            "timeout",
            {**OK_RUN, "control_steps": 9, "robustness_m": 0.5, "reached_goal": False, "min_h_ref": 3.0},
            "verdict",
            (True, False),
        ),
        (
            "timeout",
            {**OK_RUN, "control_steps": 9, "robustness_m": 0.5, "reached_goal": False, "min_h_ref": 3.0},
            "unsafe",
            (False, False),
        ),
        (
            "reached_goal",
            {**OK_RUN, "control_steps": 9, "robustness_m": -0.1, "reached_goal": True, "min_h_ref": -1.0},
            "unsafe",
            (True, True),
        ),
        (
            "reached_goal",
            {**OK_RUN, "control_steps": 9, "robustness_m": None, "reached_goal": True},
            "verdict",
            (True, True),
        ),
        (
            "reached_goal",
            {**OK_RUN, "control_steps": 0, "robustness_m": None, "reached_goal": True},
            "unsafe",
            (True, True),
        ),
        (
            "plant_stopped",
            {**OK_RUN, "control_steps": 9, "robustness_m": 2.0, "reached_goal": False, "min_h_ref": 3.0},
            "unsafe",
            (True, False),
        ),
        ("crashed", None, "unsafe", (True, True)),
        ("hung", None, "verdict", (True, True)),
    ],
)
def test_judge_never_makes_an_unknown_run_look_safe(status, metrics, failure, expected):
    assert judge(status, metrics, failure) == expected


def test_a_second_campaign_into_the_same_folder_is_refused(tmp_path):
    first = CampaignFolder(tmp_path / "c")
    first.lock()
    try:
        with pytest.raises(InputError, match="another campaign"):
            CampaignFolder(tmp_path / "c").lock()
    finally:
        first.close()
    again = CampaignFolder(tmp_path / "c")
    again.lock()
    again.close()


def test_a_sample_folder_is_replaced_whole(tmp_path):
    from taxitest.campaign.plan import Sample

    folder = CampaignFolder(tmp_path)
    sample = Sample("0001", {"k": 1.0}, {}, "abc", "s.toml")
    result = {
        "status": "reached_goal",
        "metrics": {**OK_RUN, "control_steps": 3, "robustness_m": 1.0, "reached_goal": True, "min_h_ref": 3.0},
        "files": {"log.csv": b"old", "stale.png": b"x"},
        "error": "",
        "wall_s": 1.0,
    }
    folder.write(sample, result, "verdict")
    result["files"] = {"log.csv": b"new"}
    rec = folder.write(sample, result, "verdict")
    assert sorted(p.name for p in (tmp_path / "runs" / "0001").iterdir()) == ["log.csv", "sample.json"]
    assert (tmp_path / "runs" / "0001" / "log.csv").read_bytes() == b"new"
    assert folder.finished(sample) == rec and not rec.failed
    assert [p.name for p in (tmp_path / "runs").iterdir()] == ["0001"]
    other = Sample("0001", {"k": 2.0}, {}, "def", "s.toml")
    assert folder.finished(other) is None  # same name, another scenario: not finished


def test_a_finished_sample_is_judged_by_the_campaign_that_uses_it(tmp_path):
    import json

    from taxitest.campaign.plan import Sample

    folder = CampaignFolder(tmp_path)
    sample = Sample("0001", {}, {}, "abc", "s.toml")
    metrics = {**OK_RUN, "control_steps": 3, "robustness_m": 1.0, "reached_goal": False, "min_h_ref": 5.0}
    folder.write(
        sample,
        {
            "status": "timeout",
            "metrics": metrics,
            "files": {"metrics.json": json.dumps(metrics).encode()},
            "error": "",
            "wall_s": 1.0,
        },
        "verdict",
    )
    assert folder.finished(sample).failed
    assert not folder.rejudge(folder.finished(sample), "unsafe").failed
    assert not folder.finished(sample).failed  # and its record says so from now on


def test_a_traffic_sample_counts_every_aircraft_and_pair_in_its_violation_time():
    from taxitest.campaign.store import violation_time

    ego_clean = {"time_in_violation_s": 0.0, "traffic": {"B": {"time_in_violation_s": 0.3}},
                 "separation": {"A~B": {"violation_s": 1.2}}}
    assert violation_time(ego_clean) == pytest.approx(1.5)
    assert violation_time({"time_in_violation_s": 0.25}) == 0.25
    assert violation_time({"time_in_violation_s": 0.0, "traffic": {"B": {}}}) is None  # unknown is not zero
    assert violation_time({}) is None


def test_the_summary_says_which_samples_were_unsafe():
    from types import SimpleNamespace

    from taxitest.campaign.store import make_record

    sample = SimpleNamespace(name="0003", digest="d", params={"wind": 4.0})
    metrics = dict(OK_RUN, control_steps=10, reached_goal=True, robustness_m=-0.4, min_h_ref=-1.0,
                   time_in_violation_s=0.2)
    row = make_record(sample, {"status": "reached_goal", "metrics": metrics}, "unsafe").row(["wind"])
    assert row["unsafe"] is True and row["failed"] is True and row["violation_s"] == "0.2"
