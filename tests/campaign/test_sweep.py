"""`taxitest sweep` end to end on real Dask worker processes (loopback): a 10-sample Monte Carlo over the
crosswind force and the MPC horizon on the paper's crosswind scenario (short route)."""

import csv
import json
import re
import subprocess
import sys

import pytest
from campaign_helpers import campaign_text

from taxitest.campaign.stats import clopper_pearson
from taxitest.cli import main

pytestmark = pytest.mark.slow

PARAMETERS = (
    '[parameters."disturbance.force[0]"]\nuniform = [-5.0, 0.0]\n[parameters."controller.horizon"]\nuniform = [5, 30]\n'
)


def _summary(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _stamps(runs):
    return {p.relative_to(runs): p.stat().st_mtime_ns for p in runs.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    campaign = tmp / "crosswind.toml"
    campaign.write_text(campaign_text("klaf_mpc_crosswind.toml", PARAMETERS, samples=10, seed=1))
    out = tmp / "out"
    code = main(["sweep", str(campaign), "--out", str(out), "--workers", "2"])
    return campaign, out, code


def test_summary_has_a_row_per_sample_with_the_issues_columns(swept):
    _, out, code = swept
    rows = _summary(out / "summary.csv")
    assert len(rows) == 10
    for column in (
        "sample",
        "disturbance.force[0]",
        "controller.horizon",
        "status",
        "reached_goal",
        "min_h_ref",
        "min_h_obs",
        "violation_s",
        "robustness_m",
        "wall_s",
    ):
        assert column in rows[0], column
    failed = [r for r in rows if r["failed"] == "True"]
    assert failed and len(failed) < 10, "the campaign should hold failing and safe samples"
    assert code == 1  # some sample failed
    for r in rows:
        folder = out / "runs" / r["sample"]
        assert {"scenario.toml", "log.csv", "metrics.json", "sample.json"} <= {p.name for p in folder.iterdir()}
        metrics = json.loads((folder / "metrics.json").read_text())
        assert float(r["robustness_m"]) == metrics["robustness_m"]
        assert (float(r["robustness_m"]) < 0) == (metrics["min_h_ref"] < 0)  # no obstacles: the corridor decides
        assert 5 <= int(r["controller.horizon"]) <= 30 and -5.0 <= float(r["disturbance.force[0]"]) <= 0.0


def test_report_states_the_failure_probability_with_its_interval(swept):
    _, out, _ = swept
    rows = _summary(out / "summary.csv")
    k = sum(r["failed"] == "True" for r in rows)
    e = clopper_pearson(k, 10)
    report = (out / "report.md").read_text()
    assert f"**{e.p:.3g} ({k}/10; 95 % Clopper-Pearson interval [{e.low:.3g}, {e.high:.3g}])**" in report
    assert "least robust" in report
    worst = min(rows, key=lambda r: float(r["robustness_m"]))
    assert f"taxitest run {out}/runs/{worst['sample']}/scenario.toml" in report
    for png in ("robustness_vs_parameters.png", "map.png", "robustness_cdf.png"):
        assert (out / png).stat().st_size > 10_000 and f"({png})" in report


def test_a_failing_and_a_safe_sample_rerun_alone_give_the_same_result(swept, tmp_path):
    _, out, _ = swept
    rows = _summary(out / "summary.csv")
    failing = next(r for r in rows if r["failed"] == "True")
    safe = next(r for r in rows if r["failed"] == "False")
    for row, code in ((failing, 1), (safe, 0)):
        rerun = tmp_path / row["sample"]
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "taxitest",
                "run",
                str(out / "runs" / row["sample"] / "scenario.toml"),
                "--out",
                str(rerun),
                "--no-plots",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert result.returncode == code, result.stderr
        metrics = json.loads((rerun / "metrics.json").read_text())
        assert metrics["min_h_ref"] == float(row["min_h_ref"])
        assert metrics["robustness_m"] == float(row["robustness_m"])


def test_running_it_again_runs_nothing_twice(swept, monkeypatch, capsys):
    campaign, out, _ = swept
    before = _stamps(out / "runs")
    import taxitest.campaign.sweep as sweep

    monkeypatch.setattr(sweep, "Executor", lambda *a, **k: pytest.fail("started an executor with nothing to run"))
    assert main(["sweep", str(campaign), "--out", str(out), "--workers", "2"]) == 1
    assert "10 samples, 0 run now, 10 finished before" in capsys.readouterr().out
    assert _stamps(out / "runs") == before
    assert len(_summary(out / "summary.csv")) == 10


def test_an_interrupted_campaign_resumes_where_it_stopped(swept, capsys):
    """Samples lost (as a campaign killed midway loses what had not ended) run again, and only they."""
    import shutil

    campaign, out, _ = swept
    rows = {r["sample"]: r for r in _summary(out / "summary.csv")}
    for name in ("0002", "0007"):
        shutil.rmtree(out / "runs" / name)
    kept = _stamps(out / "runs")
    main(["sweep", str(campaign), "--out", str(out), "--workers", "1"])
    assert "10 samples, 2 run now, 8 finished before" in capsys.readouterr().out
    after = _stamps(out / "runs")
    assert all(after[p] == t for p, t in kept.items())
    again = {r["sample"]: r for r in _summary(out / "summary.csv")}
    for name in ("0002", "0007"):
        assert {k: v for k, v in again[name].items() if k != "wall_s"} == {
            k: v for k, v in rows[name].items() if k != "wall_s"
        }


def test_a_changed_sample_runs_again(swept, tmp_path, capsys):
    """The identity is the resolved scenario: a changed fixed override makes every sample new."""
    import shutil

    campaign, out, _ = swept
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    old = json.loads((copy / "runs" / "0000" / "sample.json").read_text())
    changed = tmp_path / "changed.toml"
    changed.write_text(re.sub(r"samples = 10", "samples = 2", campaign.read_text()))
    main(["sweep", str(changed), "--out", str(copy), "--workers", "1", "--set", "controller.w=7.5"])
    assert "2 samples, 2 run now, 0 finished before" in capsys.readouterr().out
    new = json.loads((copy / "runs" / "0000" / "sample.json").read_text())
    assert new["params"] == old["params"] and new["digest"] != old["digest"]
    assert len(_summary(copy / "summary.csv")) == 2


def test_a_reshaped_campaign_reuses_samples_with_the_same_scenario(swept, tmp_path, capsys):
    """The identity is the scenario, not the sample's name: a campaign whose samples moved reuses them."""
    import shutil

    campaign, out, _ = swept
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    rows = _summary(copy / "summary.csv")
    values = [(float(r["disturbance.force[0]"]), int(r["controller.horizon"])) for r in rows[:3]]
    grid = campaign_text(
        "klaf_mpc_crosswind.toml",
        f'[parameters."disturbance.force[0]"]\nvalues = [{values[2][0]!r}, {values[0][0]!r}]\n'
        f'[parameters."controller.horizon"]\nvalues = [{values[2][1]}]\n',
        method="grid",
        samples=None,
    )
    path = tmp_path / "grid.toml"
    path.write_text(grid)
    main(["sweep", str(path), "--out", str(copy), "--workers", "1"])
    printed = capsys.readouterr().out
    assert "2 samples, 1 run now, 1 finished before" in printed  # (force of 0002, horizon of 0002) is sample 0002
    again = _summary(copy / "summary.csv")
    assert again[0]["robustness_m"] == rows[2]["robustness_m"] and again[0]["sample"] == "0000"
    record = json.loads((copy / "runs" / "0000" / "sample.json").read_text())
    assert record["sample"] == "0000" and record["params"]["controller.horizon"] == values[2][1]
    import tomllib

    scenario = tomllib.loads((copy / "runs" / "0000" / "scenario.toml").read_text())
    assert scenario["name"] == "test-0000" and "sample 0000" in scenario["description"]
    assert json.loads((copy / "runs" / "0000" / "metrics.json").read_text())["scenario"] == "test-0000"
