"""Robustness in metres: min over plant steps of w − ‖p − p_ref(t)‖ and ‖p − o_i‖ − Δ_i, by known answers."""

import json
import math

import numpy as np
import pytest

from taxitest.metrics import compute_metrics
from taxitest.obstacles import Obstacle
from taxitest.recorder import read_log
from taxitest.safety_monitor import SafetyMonitor


class Line:
    """A reference moving east at 1 m/s from the origin."""

    def sample(self, t):
        t = np.asarray(t, dtype=float)

        class S:
            p = np.stack([t, np.zeros_like(t)], axis=-1)
            theta = np.zeros_like(t)

        return S


def test_corridor_and_obstacle_margins_known_answers():
    monitor = SafetyMonitor(
        Line(),
        (
            Obstacle("o", (10.0, 4.0), safe_distance=2.0),
            Obstacle("m", (0.0, -20.0), velocity=(1.0, 0.0), safe_distance=5.0),
        ),
        w=8.0,
    )
    t = np.array([0.0, 10.0, 20.0])
    p = np.array([[0.0, 3.0], [10.0, 1.0], [20.0, -9.0]])
    _, _, ref = monitor.evaluate(t, p)
    r = monitor.robustness(t, p, ref.p)
    # t=0: corridor 8 - 3 = 5; obstacle o at distance hypot(10, 1) - 2; moving m at (0, -20): 23 - 5
    # t=10: corridor 7; o at distance 3 - 2 = 1; t=20: corridor 8 - 9 = -1 (outside); m at (20, -20): 11 - 5
    assert r == pytest.approx([5.0, 1.0, -1.0])
    h_ref, h_obs, _ = monitor.evaluate(t, p)
    assert np.array_equal(r < 0, (h_ref < 0) | (h_obs < 0))


def test_not_a_number_is_a_violation():
    monitor = SafetyMonitor(Line(), (Obstacle("o", (5.0, 5.0), safe_distance=float("nan")),), w=8.0)
    t = np.array([0.0, 1.0])
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert np.all(monitor.robustness(t, p, p) == -math.inf)


def test_metrics_take_the_least_and_count_a_corrupt_cell_as_a_violation():
    log = {"t": [0.0, 0.1, 0.2], "robustness_min_hold": [3.0, 0.5, 2.0]}
    assert compute_metrics(log, {"status": "timeout"}, 0.1, obstacles=0)["robustness_m"] == 0.5
    log["robustness_min_hold"][2] = math.nan
    assert compute_metrics(log, {"status": "timeout"}, 0.1, obstacles=0)["robustness_m"] == -math.inf
    assert (
        compute_metrics({"t": [0.0]}, {}, 0.1, obstacles=0)["robustness_m"] is None
    )  # a log written before the column


@pytest.mark.slow
def test_a_run_logs_the_least_margin_of_each_hold(tmp_path):
    """Without obstacles the least margin is w − √(w² − 2 min h_ref) exactly, and it is the minimum of the
    per-hold column, which is at most the margin of each logged control step."""
    from campaign_helpers import SCENARIOS, SHORT_ROUTE

    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    scenario = load_scenario(SCENARIOS / "klaf_mpc_crosswind_no_observer.toml", [SHORT_ROUTE])
    result = run_scenario(scenario, tmp_path / "run", progress=False, plots=False)
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    w = scenario.controller.w
    assert m["robustness_m"] == pytest.approx(w - math.sqrt(w * w - 2 * m["min_h_ref"]), abs=1e-6)
    log = read_log(tmp_path / "run" / "log.csv")
    per_hold = np.array(log["robustness_min_hold"])
    at_step = w - np.array(log["tracking_error"])
    assert m["robustness_m"] == per_hold.min()
    assert np.all(per_hold <= at_step + 1e-6)
    assert result.metrics["robustness_m"] == m["robustness_m"]
