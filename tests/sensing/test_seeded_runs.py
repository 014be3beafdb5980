"""`seed` drives every random draw of a run: a run repeats from its resolved scenario.toml alone, to the bit (wall
times aside), and another seed draws other noise."""

import csv
from pathlib import Path

from taxitest.experiment import run_scenario
from taxitest.scenario.schema import load_scenario

REPO = Path(__file__).resolve().parents[2]
NOISY = ['route.to="HS 05/23 A#24"', "output.plots=false", 'sensors.type="noisy"', "sensors.gnss_sigma_m=0.5",
         "sensors.gnss_bias_walk_m_per_sqrt_s=0.05", "sensors.heading_sigma_deg=1.0", "seed=5"]
WALL = ("solve_ms",)  # wall time, not the run's


def _log(folder: Path) -> dict[str, list[str]]:
    with open(folder / "log.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0] if k not in WALL}


def test_a_noisy_run_repeats_from_its_resolved_scenario_and_another_seed_differs(tmp_path):
    first = run_scenario(load_scenario(REPO / "scenarios" / "klaf_mpc_none.toml", NOISY), tmp_path / "a",
                         progress=False)
    resolved = tmp_path / "a" / "scenario.toml"
    again = run_scenario(load_scenario(resolved), tmp_path / "b", progress=False)
    run_scenario(load_scenario(resolved, ["seed=6"]), tmp_path / "c", progress=False)
    a, b, c = _log(tmp_path / "a"), _log(tmp_path / "b"), _log(tmp_path / "c")
    assert first.outcome.status == again.outcome.status == "reached_goal"
    assert a == b  # every column, every digit written
    volatile = ("wall_s", "real_time_factor", "solve_ms_median", "solve_ms_p95", "solve_ms_max", "provenance")
    assert {k: v for k, v in first.metrics.items() if k not in volatile} == {
        k: v for k, v in again.metrics.items() if k not in volatile}
    estimated = ("x_est", "y_est", "theta_est", "speed_est")
    assert a["x_est"] != a["x"]  # the noise is there
    assert all(a[k] != c[k] for k in estimated)  # other noise: other estimates
