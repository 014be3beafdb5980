"""Attacks on results folders that passed before: a file system that fills up (the log takes the last
byte, so metrics.json had no room), a batch or study whose summary outlived the runs it described, two
scenarios of one name in a mismatch study, Ctrl-C that a study did not stop for."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from full_disk import FullDisk

import taxitest.experiment
import taxitest.runner
from taxitest.cli import main
from taxitest.recorder import read_log
from taxitest.results_folder import RESERVE_NAME

LINE = "[[-1122.8, 174.5], [-1024.3, 157.2]]"  # 100 m of runway 10 at KLAF [m]
SAFE = f'name = "safe"\nairport = "KLAF"\n[route]\nline = {LINE}\nspeed = 3.0\n[output]\nplots = false\n'
def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def test_a_full_file_system_keeps_the_log_and_its_metrics(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    out.mkdir()
    FullDisk(out, 48 * 1024, monkeypatch)
    code = main(["run", write(tmp_path, "s", SAFE), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "io_error" in err[0] and "No space left on device" in err[0], err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "io_error" and metrics["safe"] is False and "log.csv" in metrics["reason"]
    rows = len(read_log(out / "log.csv")["t"])
    assert 0 < rows == metrics["control_steps"]
    assert (out / "log.csv").read_bytes().endswith(b"\n")
    assert not (out / RESERVE_NAME).exists()


def test_a_full_file_system_before_the_run_is_a_fault_not_bad_input(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "filler").write_bytes(b"x" * 8192)
    FullDisk(out, 8192, monkeypatch)
    code = main(["run", write(tmp_path, "s", SAFE), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "No space left on device" in err[0], err
    assert not (out / "log.csv").exists() and not (out / RESERVE_NAME).exists()


def test_the_reserve_is_gone_after_a_run(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", write(tmp_path, "s", SAFE), "--out", str(out), "--quiet"]) == 0
    assert not (out / RESERVE_NAME).exists()


# -- summaries that outlive their runs --------------------------------------------------------------------

def _stale(folder: Path, *names: str):
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).write_text("| old | safe |\n")


def test_a_batch_whose_runs_all_fail_to_start_leaves_no_old_summary(tmp_path, capsys):
    out = tmp_path / "out"
    _stale(out, "summary.csv", "summary.md")
    bad = write(tmp_path, "bad", SAFE.replace("speed = 3.0", "speed = nan"))
    assert main(["batch", bad, "--out", str(out), "--quiet"]) == 2
    assert not (out / "summary.csv").exists() and not (out / "summary.md").exists()


def test_ctrl_c_while_a_batch_builds_its_next_run_keeps_the_summary_of_the_runs_so_far(tmp_path, monkeypatch,
                                                                                      capsys):
    out = tmp_path / "out"
    build = taxitest.experiment.build_parts
    calls = []

    def second_interrupted(scenario):
        calls.append(scenario.name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return build(scenario)

    monkeypatch.setattr(taxitest.experiment, "build_parts", second_interrupted)
    first, second = write(tmp_path, "first", SAFE.replace('"safe"', '"first"')), write(tmp_path, "second", SAFE)
    assert main(["batch", first, second, "--out", str(out), "--quiet"]) == 1
    summary = (out / "summary.csv").read_text()
    assert "first" in summary and "second" not in summary.split("\n", 1)[1]
    assert "interrupted" in capsys.readouterr().err


def test_ctrl_c_while_a_batch_plots_keeps_the_summary(tmp_path, monkeypatch, capsys):
    import taxitest.plotting.run_plots

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(taxitest.plotting.run_plots, "plot_run", interrupted)
    path = write(tmp_path, "s", SAFE.replace("plots = false", "plots = true"))
    assert main(["batch", path, write(tmp_path, "t", SAFE.replace('"safe"', '"t"')), "--out", str(tmp_path / "out"),
                 "--quiet"]) == 1
    rows = (tmp_path / "out" / "summary.csv").read_text().strip().splitlines()
    assert len(rows) == 2 and rows[1].startswith("safe,")  # the interrupted run's row; the next run never started
    assert not (tmp_path / "out" / "t").exists()


def test_a_mismatch_study_refuses_two_scenarios_of_one_name(tmp_path, capsys):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "same.toml").write_text('aircraft = "c172p"\n' + SAFE.replace('"safe"', '"same"'))
    same = [str(tmp_path / folder / "same.toml") for folder in ("a", "b")]
    code = main(["mismatch", *same, "--out", str(tmp_path / "out"), "--set", "duration=2.0"])
    assert code == 2
    assert "key name: 'same' is also the name of" in capsys.readouterr().err


def test_a_mismatch_study_stops_at_ctrl_c(tmp_path, monkeypatch, capsys):
    from taxitest.runner import Outcome

    runs = []

    def interrupted(self):
        runs.append(self.info.name)
        return Outcome("interrupted", 0.0, "interrupted by the user")

    monkeypatch.setattr(taxitest.runner.Loop, "run", interrupted)
    paths = [write(tmp_path, n, 'aircraft = "c172p"\n' + SAFE.replace('"safe"', f'"{n}"')) for n in ("one", "two")]
    assert main(["mismatch", *paths, "--out", str(tmp_path / "out")]) == 1
    assert runs == ["one"]  # neither the JSBSim half nor the second scenario ran after Ctrl-C
    assert "stopped" in capsys.readouterr().err


def test_a_mismatch_study_with_no_run_leaves_no_old_table(tmp_path, capsys):
    out = tmp_path / "out"
    _stale(out, "mismatch.md")
    bad = write(tmp_path, "bad", SAFE.replace("speed = 3.0", "speed = nan"))
    assert main(["mismatch", bad, "--out", str(out)]) == 2
    assert not (out / "mismatch.md").exists()



def test_a_run_that_filled_the_disk_is_not_plotted_and_says_why_it_stopped(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    out.mkdir()
    FullDisk(out, 48 * 1024, monkeypatch)
    code = main(["run", write(tmp_path, "s", SAFE.replace("plots = false", "plots = true")), "--out", str(out),
                 "--quiet"])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 1 and len(err) == 1 and f"io_error: {out / 'log.csv'}: No space left on device" in err[0], err
    assert "verdict: FAILED" in captured.out
    assert json.loads((out / "metrics.json").read_text())["status"] == "io_error"
    assert not list(out.glob("*.png"))


def test_the_report_lists_the_files_the_run_wrote(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", write(tmp_path, "s", SAFE), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert f"results in {out}/ (scenario.toml, log.csv, columns.csv, metrics.json)\n" in capsys.readouterr().out


def test_the_tables_state_the_verdict(tmp_path):
    from taxitest.commands.compare import table

    text = table([("unsafe run", {"reached_goal": True, "safe": False, "min_h_ref": 3.0})], markdown=True)
    header, _, row = text.splitlines()
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in row.split("|")]))
    assert cells["goal"] == "yes" and cells["safe"] == "no"


def test_an_earlier_runs_columns_file_is_removed(tmp_path):
    from taxitest.results_folder import ResultsFolder

    (tmp_path / "columns.csv").write_text("column,unit,meaning\nraw_old,1,an earlier run's\n")
    with ResultsFolder(tmp_path) as folder:
        folder.clear()
    assert not (tmp_path / "columns.csv").exists()


# -- --out paths that were misread ------------------------------------------------------------------------

def test_a_scenario_file_inside_its_own_results_folder_is_not_deleted(tmp_path, capsys):
    folder = tmp_path / "d"
    folder.mkdir()
    path = folder / "scenario.toml"
    path.write_text("# my notes\n" + SAFE)
    assert main(["run", str(path), "--out", str(folder), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"--out {folder}: {path} is in it" in err and len(err.strip().splitlines()) == 1
    assert path.read_text().startswith("# my notes")


@pytest.mark.parametrize("command", ["run", "batch", "mismatch"])
def test_an_empty_out_is_refused_not_read_as_the_default_or_the_working_folder(tmp_path, monkeypatch, capsys, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "summary.csv").write_text("mine\n")
    assert main([command, write(tmp_path, "s", SAFE), "--out", " "]) == 2
    assert "--out ' ': is empty" in capsys.readouterr().err
    assert (tmp_path / "summary.csv").read_text() == "mine\n" and not (tmp_path / "results").exists()


@pytest.mark.parametrize("make, words", [
    (lambda p: p.symlink_to(p.parent / "nowhere"), "a symbolic link to nothing"),
    (lambda p: p.write_text(""), "a file is there, not a folder"),
])
def test_an_out_that_is_not_a_folder_says_what_is_there(tmp_path, capsys, make, words):
    out = tmp_path / "out"
    make(out)
    assert main(["run", write(tmp_path, "s", SAFE), "--out", str(out), "--quiet"]) == 2
    assert f"{out}: cannot use as a results folder: {words}" in capsys.readouterr().err
