"""Faults and neighbours cannot make a run look safe: two runs into one folder, names that try to
escape results/, a full disk, SIGTERM, Ctrl-C, kill -9. Real processes where the fault is the OS's."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taxitest.cli import main
from taxitest.recorder import read_log

LINE = "[[-1122.8, 174.5], [-1024.3, 157.2]]"  # 100 m of runway 10 at KLAF [m]
SAFE = f'name = "safe"\nairport = "KLAF"\n[route]\nline = {LINE}\nspeed = 3.0\n[output]\nplots = false\n'
# A crosswind the controller cannot hold against on the line: it leaves the corridor and never arrives.
UNSAFE = (f'name = "unsafe"\nairport = "KLAF"\nduration = 60.0\n[route]\nline = {LINE}\nspeed = 1.0\n'
          '[controller]\nreference_cbf = false\n[disturbance]\nforce = [0.0, 3.0]\n[output]\nplots = false\n')
# Slow enough to be caught mid-run: 200 s of simulated time.
LONG = f'name = "long"\nairport = "KLAF"\n[route]\nline = {LINE}\nspeed = 0.5\n[output]\nplots = false\n'
TIMEOUT_S = 240.0


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _taxitest(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "taxitest", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _wait_for_rows(log: Path, proc: subprocess.Popen, rows: int = 2, limit_s: float = 120.0):
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if log.exists() and len(log.read_bytes().splitlines()) > rows:
            return
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before it could be interrupted: {proc.communicate()}")
        time.sleep(0.05)
    raise AssertionError("no rows were logged")


def _assert_whole_rows(log: Path) -> int:
    data = log.read_bytes()
    assert data.endswith(b"\n")
    lines = data.decode().splitlines()
    width = lines[0].count(",")
    assert all(line.count(",") == width for line in lines[1:])  # no text columns contain commas here
    return len(lines) - 1


@pytest.mark.slow
def test_two_runs_into_one_folder_never_share_a_verdict(tmp_path):
    safe, unsafe = _write(tmp_path, "safe", SAFE), _write(tmp_path, "unsafe", UNSAFE)
    out = tmp_path / "shared"
    # the unsafe run holds the folder; the safe one started into it meanwhile is refused at once
    first = _taxitest("run", unsafe, "--out", out, "--realtime", "5")  # paced: it still runs when the second starts
    _wait_for_rows(out / "log.csv", first)
    second = _taxitest("run", safe, "--out", out)
    _, err2 = second.communicate(timeout=TIMEOUT_S)
    assert second.returncode == 2 and "in use by another run" in err2 and len(err2.strip().splitlines()) == 1, err2
    first.communicate(timeout=TIMEOUT_S)
    assert first.returncode == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "unsafe" and not metrics["safe"] and metrics["min_h_ref"] < 0
    assert metrics["control_steps"] == len(read_log(out / "log.csv")["t"])
    # started together: a run that runs gives its own verdict (unsafe 1, safe 0); one that is refused, 2
    procs = {name: _taxitest("run", path, "--out", out) for name, path in (("unsafe", unsafe), ("safe", safe))}
    codes = {name: p.wait(timeout=TIMEOUT_S) for name, p in procs.items()}
    assert codes["unsafe"] in (1, 2) and codes["safe"] in (0, 2) and codes != {"unsafe": 2, "safe": 2}, codes
    metrics = json.loads((out / "metrics.json").read_text())
    assert codes[metrics["scenario"]] != 2 and metrics["safe"] == (metrics["scenario"] == "safe")
    assert metrics["control_steps"] == len(read_log(out / "log.csv")["t"])


HOSTILE_NAMES = ["/", "../x", "../../escape", "/tmp/absolute_taxitest", "..", ".", "a/../../b", "~", "\\..\\y",
                 "results/../../z"]


@pytest.mark.slow
def test_no_scenario_name_writes_outside_the_results_folder(tmp_path, monkeypatch, capsys):
    work = tmp_path / "a" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    outside = [Path("/log.csv"), Path("/metrics.json"), Path("/tmp/absolute_taxitest"), tmp_path / "escape",
               tmp_path / "a" / "x", tmp_path / "z"]
    assert not any(p.exists() for p in outside)
    scenarios = []
    for i, name in enumerate(HOSTILE_NAMES):
        scenarios.append(_write(tmp_path, f"s{i}", SAFE.replace('name = "safe"', f"name = {json.dumps(name)}")))
    for path in scenarios:
        assert main(["run", str(path), "--set", "duration=1.0", "--quiet"]) == 1  # too short to arrive: timeout
    capsys.readouterr()
    written = [p for p in tmp_path.rglob("*") if p.is_file() and p not in scenarios]
    assert len(written) >= 3 * len(HOSTILE_NAMES)  # scenario.toml, log.csv, metrics.json (+ lock) each
    assert all(p.parent.parent == work / "results" for p in written), written
    assert not any(p.exists() for p in outside)


def _limit_file_size():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (40_000, resource.RLIM_INFINITY))


@pytest.mark.slow
def test_a_full_disk_is_an_io_error_that_keeps_whole_rows(tmp_path):
    # RLIMIT_FSIZE makes the kernel refuse log.csv past 40 kB mid-run, as a full disk does (a short
    # write, then an error); the small files (scenario.toml, metrics.json) still fit
    out = tmp_path / "out"
    proc = _taxitest("run", _write(tmp_path, "s", SAFE), "--out", out, preexec_fn=_limit_file_size)
    stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 1, stderr
    assert "io_error" in stderr and str(out / "log.csv") in stderr and "Traceback" not in stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "io_error" and "log.csv" in metrics["reason"]
    assert metrics["safe"] is False  # an incomplete record proves nothing
    rows = _assert_whole_rows(out / "log.csv")
    assert 0 < rows == metrics["control_steps"] and (out / "log.csv").stat().st_size <= 40_000


@pytest.mark.slow
@pytest.mark.parametrize("sig, words", [(signal.SIGTERM, "SIGTERM"), (signal.SIGINT, "interrupted")])
def test_sigterm_and_ctrl_c_keep_log_and_metrics_and_exit_1(tmp_path, sig, words):
    out = tmp_path / "out"
    proc = _taxitest("run", _write(tmp_path, "long", LONG), "--out", out)
    _wait_for_rows(out / "log.csv", proc)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 1 and "Traceback" not in stderr, stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and words in metrics["reason"] and not metrics["reached_goal"]
    assert _assert_whole_rows(out / "log.csv") == metrics["control_steps"] > 0
    assert "interrupted" in stdout


@pytest.mark.slow
def test_kill_9_keeps_every_row_up_to_the_last_flush(tmp_path):
    out = tmp_path / "out"
    proc = _taxitest("run", _write(tmp_path, "long", LONG), "--out", out)
    _wait_for_rows(out / "log.csv", proc, rows=20)
    proc.kill()
    proc.wait(timeout=TIMEOUT_S)
    assert _assert_whole_rows(out / "log.csv") >= 20
    assert not (out / "metrics.json").exists()  # no verdict at all rather than one of another run
    # the next run into the folder is not blocked by the dead one's lock
    proc = _taxitest("run", _write(tmp_path, "safe", SAFE), "--out", out)
    proc.communicate(timeout=TIMEOUT_S)
    assert proc.returncode == 0


def test_ctrl_c_while_building_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    import taxitest.experiment

    def interrupted(scenario):
        raise KeyboardInterrupt

    monkeypatch.setattr(taxitest.experiment, "build_parts", interrupted)
    assert main(["run", str(_write(tmp_path, "s", SAFE)), "--out", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err.strip() == "taxitest: interrupted"
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_ctrl_c_while_plotting_keeps_the_true_verdict(tmp_path, monkeypatch, capsys):
    import taxitest.plotting.run_plots

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(taxitest.plotting.run_plots, "plot_run", interrupted)
    path = _write(tmp_path, "s", SAFE.replace("plots = false", "plots = true"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "while plotting" in err[0] and "metrics.json are complete" in err[0]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["status"] == "reached_goal" and metrics["safe"]


def test_deferred_signals_arrive_after_the_block():
    from taxitest.interrupts import Terminated, deferred

    done = []
    with pytest.raises(Terminated):
        with deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
            done.append(True)
    assert done == [True]
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
