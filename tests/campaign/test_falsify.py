"""`taxitest falsify` on the paper's crosswind-with-obstacles scenario over the crosswind force and the observer
gain: a violation within 24 evaluations, and a counterexample that fails again when run alone."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from campaign_helpers import SHORT_ROUTE, campaign_text

from taxitest.campaign.falsify import Space
from taxitest.campaign.spec import Parameter
from taxitest.cli import main

PARAMETERS = (
    '[parameters."disturbance.force[0]"]\nuniform = [-3.0, 0.0]\n'
    '[parameters."controller.observer_gain"]\nuniform = [0.0, 0.5]\n'
)


def test_the_search_box_maps_to_parameter_values():
    space = Space(
        (
            Parameter("a", "uniform", low=-3.0, high=0.0),
            Parameter("g", "loguniform", low=1e-3, high=1e-1),
            Parameter("h", "uniform", low=5.0, high=30.0, integer=True),
            Parameter("c", "choice", values=("x", "y")),
        )
    )
    values = space.values([0.5, 0.5, 1.0], np.random.default_rng(0))
    assert (
        values["a"] == -1.5 and values["g"] == pytest.approx(1e-2) and values["h"] == 30 and values["c"] in ("x", "y")
    )
    with pytest.raises(Exception, match="continuous"):
        Space((Parameter("c", "choice", values=(1, 2)),))


@pytest.mark.slow
def test_falsification_finds_a_violation_that_fails_again_alone(tmp_path, capsys):
    campaign = tmp_path / "falsify.toml"
    # the first 25 s of the route hold the first obstacle; only a violation counts, not the unfinished route
    campaign.write_text(
        campaign_text(
            "klaf_mpc_crosswind_obstacles.toml",
            PARAMETERS,
            samples=1,
            seed=0,
            fixed=(SHORT_ROUTE, "duration = 25.0"),
            extra='failure = "unsafe"\n',
        )
    )
    out = tmp_path / "out"
    code = main(
        ["falsify", str(campaign), "--budget", "24", "--out", str(out), "--workers", "2", "--stop-at-violation"]
    )
    assert code == 1
    with open(out / "history.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    cma = [r for r in rows if r["method"] == "cmaes"]
    first = next(int(r["evaluation"]) for r in cma if r["violation"] == "True")
    assert first <= 24
    assert any(r["method"] == "random" for r in rows)  # the baseline at the same budget and seed
    report = (out / "report.md").read_text()
    assert "random search" in report and "first violation at" in report
    assert (out / "convergence.png").stat().st_size > 10_000
    least = min(float(r["robustness_m"]) for r in rows)
    assert least < 0
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "taxitest",
            "run",
            str(out / "counterexample.toml"),
            "--out",
            str(tmp_path / "alone"),
            "--no-plots",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 1, result.stderr
    import json

    alone = json.loads((tmp_path / "alone" / "metrics.json").read_text())
    assert alone["robustness_m"] == least
    assert "counterexample" in capsys.readouterr().out
