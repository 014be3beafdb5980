"""`taxitest batch`: progress as "run i/n", --quiet, one line saying why a run failed, its folder locked; each run
judged against its scenario's `expect`, so that documented failures are findings."""

import csv

import pytest

from taxitest.cli import main
from taxitest.commands.batch import expectation_mismatch, run_outcome
from taxitest.progress import ProgressBar
from taxitest.results_folder import ResultsFolder

LINE = "[[-1122.8, 174.5], [-1063.7, 164.1]]"  # 60 m of runway 10 at KLAF [m]
SAFE = f'name = "safe"\nairport = "KLAF"\n[route]\nline = {LINE}\nspeed = 3.0\n[output]\nplots = false\n'
UNSAFE = (f'name = "unsafe"\nairport = "KLAF"\nduration = 15.0\n[route]\nline = {LINE}\nspeed = 1.0\n'
          '[controller]\nreference_cbf = false\n[disturbance]\nforce = [0.0, 3.0]\n[output]\nplots = false\n')


@pytest.fixture
def scenarios(tmp_path):
    paths = []
    for name, text in (("safe", SAFE), ("unsafe", UNSAFE)):
        paths.append(tmp_path / f"{name}.toml")
        paths[-1].write_text(text)
    return [str(p) for p in paths]


@pytest.mark.slow
def test_progress_says_which_run_and_a_failure_says_why(tmp_path, scenarios, monkeypatch, capsys):
    monkeypatch.setattr(ProgressBar, "wanted", staticmethod(lambda stream=None: True))
    assert main(["batch", *scenarios, "--out", str(tmp_path / "out")]) == 1
    captured = capsys.readouterr()
    assert "run 1/2 safe [" in captured.err and "run 2/2 unsafe [" in captured.err
    assert "100.0%" in captured.err.split("run 2/2")[0]  # the first arrived
    lines = captured.out.splitlines()
    assert "safe: ok (reached_goal, t = " in lines[0]
    failed = next(line for line in lines if line.startswith("unsafe: "))
    assert "FAILED: timeout at t = 15.0 s" in failed and "unsafe: min h_ref" in failed and "s in violation" in failed
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("scenario,") and ",safe," in summary[0] and len(summary) == 3


@pytest.mark.slow
def test_quiet_turns_the_bar_off(tmp_path, scenarios, monkeypatch, capsys):
    monkeypatch.setattr(ProgressBar, "wanted", staticmethod(lambda stream=None: True))
    assert main(["batch", scenarios[0], "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert "[" not in capsys.readouterr().err
    assert main(["run", scenarios[0], "--out", str(tmp_path / "out2"), "--quiet"]) == 0
    assert "[" not in capsys.readouterr().err


def test_a_batch_folder_in_use_is_refused(tmp_path, scenarios, capsys):
    with ResultsFolder(tmp_path / "out"):
        assert main(["batch", *scenarios, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "in use by another run" in err[0]


def test_run_check_builds_without_running_or_writing(tmp_path, scenarios, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", scenarios[0], "--check"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("safe: ok: a straight line, 60 m") and "obstacles: 0" in out
    assert not (tmp_path / "results").exists()
    assert main(["run", scenarios[0], "--check", "--set", "controller.w=nan"]) == 2


# 60 m of KLAF runway 10 under a crosswind, with the corridor barrier off: blown out of the corridor
# within the 20 s it is given (≈ 0.3 s of CPU)
BLOWN_OUT = """
name = "{name}"
airport = "KLAF"
duration = 20.0
{expect}
[route]
line = [[-1122.8, 174.5], [-1062.8, 164.0]]
speed = 3.0
stop_at_end = true
decel = 0.3
[model]
force_min = -3.0
force_max = 3.0
[controller]
reference_cbf = false
horizon = 10
q_diag = [1000.0, 1000.0, 1000.0, 1000.0, 100000.0, 1000.0]
[disturbance]
force = [0.0, -1.5]
"""


def _metrics(**kw):
    base = {"status": "reached_goal", "reached_goal": True, "control_steps": 100, "min_h_ref": 3.0, "min_h_obs": None,
            "obstacles": 0, "nonfinite_barrier_steps": 0, "time_in_violation_s": 0.0}
    base.update(kw)
    return base


@pytest.mark.parametrize(
    "metrics, outcome",
    [
        (_metrics(), "safe"),
        (_metrics(min_h_ref=-0.1), "unsafe"),
        (_metrics(obstacles=1, min_h_obs=-2.0), "unsafe"),
        (_metrics(nonfinite_barrier_steps=3), "unsafe"),
        (_metrics(obstacles=None), "failed"),  # not safe, yet nothing measured unsafe: the record has a gap
        (_metrics(status="timeout", reached_goal=False), "no_goal"),
        (_metrics(status="timeout", reached_goal=False, min_h_ref=-5.0), "unsafe"),
        (_metrics(status="error", reached_goal=False), "failed"),
        (_metrics(status="error", reached_goal=False, min_h_ref=-5.0), "failed"),
        (_metrics(status="plant_stopped", reached_goal=False), "failed"),
        (_metrics(status="interrupted", reached_goal=False), "failed"),
        (_metrics(control_steps=0, min_h_ref=None), "failed"),
    ],
)
def test_run_outcome(metrics, outcome):
    assert run_outcome(metrics) == outcome
    assert expectation_mismatch(outcome, metrics) is None or outcome == "failed"


def _pair(margin, violation_s=0.0, finite=True):
    return {"min_distance_m": None if margin is None else 10.0 + margin, "safe_distance_m": 10.0, "margin_m": margin,
            "violation_s": violation_s, "finite": finite, "evaluated": True}


@pytest.mark.parametrize(
    "metrics, outcome",
    [
        (_metrics(traffic={"b": _metrics()}, separation={"b~ego": _pair(5.0)}, separation_safe=True), "safe"),
        # a pair closer than its Δ, another aircraft out of its corridor, a distance that was not finite: each
        # measured unsafe (they were "failed", "a gap in the record", while the ego's own barriers held)
        (_metrics(traffic={}, separation={"ego~tug": _pair(-1.6, 0.29)}, separation_safe=False), "unsafe"),
        (_metrics(traffic={"b": _metrics(min_h_ref=-63.7, time_in_violation_s=9.3)},
                  separation={"b~ego": _pair(1.8)}, separation_safe=True), "unsafe"),
        (_metrics(traffic={"b": _metrics()}, separation={"b~ego": _pair(None, 0.1, finite=False)},
                  separation_safe=False), "unsafe"),
        (_metrics(status="timeout", reached_goal=False, traffic={}, separation={"ego~tug": _pair(-1.0, 0.5)},
                  separation_safe=False), "unsafe"),
    ],
)
def test_run_outcome_of_a_traffic_run(metrics, outcome):
    assert run_outcome(metrics) == outcome


def test_a_traffic_mismatch_says_which_pair_or_aircraft():
    message = expectation_mismatch("safe", _metrics(traffic={}, separation={"ego~tug": _pair(-1.6, 0.29)},
                                                    separation_safe=False))
    assert message.startswith("expected safe, got unsafe (") and "separation ego~tug 8.40 m < Δ 10.00 m" in message


def test_a_failed_run_matches_no_expectation():
    crashed = _metrics(status="error", reached_goal=False, reason="RuntimeError: boom", min_h_ref=-5.0)
    for expect in ("safe", "unsafe", "no_goal"):
        message = expectation_mismatch(expect, crashed)
        assert message.startswith(f"expected {expect}, got failed") and "boom" in message


def test_mismatch_says_what_happened():
    message = expectation_mismatch("safe", _metrics(min_h_ref=-10.14))
    assert message == "expected safe, got unsafe (min h_ref -10.1, reached_goal)"


def test_batch_exits_0_when_every_run_is_as_expected_and_names_those_that_are_not(tmp_path, capsys):
    expected = tmp_path / "expected.toml"
    expected.write_text(BLOWN_OUT.format(name="blown_expected", expect='expect = "unsafe"'))
    unexpected = tmp_path / "unexpected.toml"
    unexpected.write_text(BLOWN_OUT.format(name="blown_unexpected", expect=""))  # default: safe
    assert main(["batch", str(expected), "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "blown_expected: FAILED: " in out and "; as expected (unsafe)" in out
    assert "1 of 1 runs as their scenarios expect" in out
    assert main(["batch", str(expected), str(unexpected), "--out", str(tmp_path / "b"), "--no-plots"]) == 1
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.startswith("blown_unexpected: "))
    assert "FAILED: " in line and line.endswith(")") and "; NOT AS EXPECTED: expected safe, got unsafe" in line
    assert "not as expected: blown_unexpected (expected safe, got unsafe" in out
    with open(tmp_path / "b" / "summary.csv", newline="") as fh:
        rows = {r["scenario"]: r for r in csv.DictReader(fh)}
    assert rows["blown_expected"]["expect"] == "unsafe" and rows["blown_expected"]["outcome"] == "unsafe"
    assert rows["blown_unexpected"]["expect"] == "safe" and rows["blown_unexpected"]["outcome"] == "unsafe"
    summary = (tmp_path / "b" / "summary.md").read_text()
    assert "| expect | outcome |" in summary and "| safe | unsafe |" in summary


def test_run_keeps_its_exit_codes_whatever_the_expectation(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BLOWN_OUT.format(name="blown", expect='expect = "unsafe"'))
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--no-plots"]) == 1


def test_bad_expectation_is_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(BLOWN_OUT.format(name="blown", expect='expect = "fine"'))
    assert main(["batch", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "key expect" in err[0] and "'no_goal'" in err[0]
