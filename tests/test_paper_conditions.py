"""The paper's four conditions on KLAF (Purdue University Hangar 1 to runway 28), run from the
scenario files in scenarios/, judged on the plant's logged barrier values.

What the paper claims and what these runs show (numbers in README.md, "Results"):
- MPC-CBF (with the disturbance observer, the code's braking bounds) reaches the hold point with
  h_ref ≥ 0 and h_obs ≥ 0 at every plant step in all four conditions;
- under the crosswind, the paper's MPC without the reference CBF is blown off the route, while the
  paper's MPC-CBF stays near it, though its error to p_ref(t) exceeds w for a while (no observer);
- PID-CBF with the paper's gains does not reach the goal safely.
"""

from pathlib import Path

import pytest

from taxitest.experiment import run_scenario
from taxitest.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

pytestmark = pytest.mark.slow


def _run(name: str, tmp_path_factory) -> dict:
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    return run_scenario(scenario, tmp_path_factory.mktemp(name), progress=False, plots=False).metrics


@pytest.mark.parametrize("condition", ["none", "obstacles", "crosswind", "crosswind_obstacles"])
def test_mpc_cbf_is_safe_in_all_four_conditions(condition, tmp_path_factory):
    m = _run(f"klaf_mpc_{condition}", tmp_path_factory)
    assert m["reached_goal"], m["status"]
    assert m["min_h_ref"] >= 0.0
    assert m["time_in_violation_s"] == 0.0
    if "obstacles" in condition:
        assert m["min_h_obs"] >= 0.0
    else:
        assert m["min_h_obs"] is None


def test_without_the_reference_cbf_the_crosswind_pushes_mpc_out(tmp_path_factory):
    """The paper's Fig. 4 in its own setting (u_F in [0, 4], no observer)."""
    with_cbf = _run("klaf_mpc_crosswind_paper_bounds", tmp_path_factory)
    without = _run("klaf_mpc_crosswind_no_ref_cbf", tmp_path_factory)
    assert without["max_cross_track_m"] > 5 * 8.0 and not without["reached_goal"]
    assert with_cbf["reached_goal"] and with_cbf["max_cross_track_m"] < 8.0
    # but not "safe for all time": the tracking error to p_ref(t) exceeds w for a while
    assert with_cbf["min_h_ref"] < 0.0


def test_on_a_straight_runway_the_reference_cbf_keeps_mpc_inside_where_mpc_alone_leaves(tmp_path_factory):
    """The issue's known answer, in the one setting of ours where it holds strictly (discrete-time CBF,
    θ weight 10⁴, observer; README "Results" lists the settings where it does not)."""
    with_cbf = _run("runway_crosswind_discrete_ref_cbf", tmp_path_factory)
    without = _run("runway_crosswind_no_ref_cbf", tmp_path_factory)
    assert without["min_h_ref"] < 0.0 and without["time_in_violation_s"] > 1.0
    assert with_cbf["min_h_ref"] >= 0.0 and with_cbf["time_in_violation_s"] == 0.0


def test_three_linearisations_per_step_keep_the_papers_controller_inside(tmp_path):
    """The issue's acceptance command: the no-observer file fails at N = 20 with one linearisation per step
    (min h_ref −10.1) and passes with three (measured +5.5); log.csv says three rounds every step."""
    from taxitest.cli import main
    from taxitest.recorder import read_log

    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / "klaf_mpc_crosswind_no_observer.toml"), "--set", "controller.sqp_iterations=3",
                 "--out", str(out), "--no-plots"])
    assert code == 0
    log = read_log(out / "log.csv")
    assert min(log["h_ref_min_hold"]) >= 0.0
    assert set(log["iterations"]) <= {1.0, 2.0, 3.0} and max(log["iterations"]) == 3.0
