"""`taxitest batch`: progress as "run i/n", --quiet, one line saying why a run failed, its folder locked."""

import pytest

from taxitest.cli import main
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
