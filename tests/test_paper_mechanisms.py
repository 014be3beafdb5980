"""Why the paper's MPC-CBF fails where it fails, each mechanism on a short, targeted run (README "Results";
the full-route rows are the `make paper` batch).

- One linearisation per step lags the converged solve: from the logged state of the failing run
  (scenarios/klaf_mpc_crosswind_no_observer.toml, N = 20, t = 198 s, 4.0 m downwind and 2.3 m ahead of
  p_ref(t)), SQP to convergence and IPOPT turn the nose into the wind and stay inside the corridor; one
  linearisation about the shifted plan does not make that turn, then turns the other way and leaves.
- Without a brake (the paper's u_F ≥ 0) a tailwind stronger than the friction at v_ref (1.5 N against
  f0·v_ref = 0.9 N) carries the vehicle ahead of p_ref(t) by more than w, however long the horizon.
"""

from pathlib import Path

import numpy as np
import pytest

from taxitest.experiment import run_scenario
from taxitest.frames import wrap_angle
from taxitest.interfaces import Pose
from taxitest.plants.unicycle import UnicyclePlant
from taxitest.scenario import load_scenario
from taxitest.scenario.build import build_controller, build_parts

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
# log.csv of klaf_mpc_crosswind_no_observer (N = 20, one linearisation) at t = 198.0 s
STATE_198 = np.array([785.764132, -69.7764684, -0.548544504, -2.79860177, -0.980469923, 0.0158252616])

pytestmark = pytest.mark.slow


def _window(overrides: list[str], seconds: float = 8.0):
    """Closed loop from STATE_198 on the scenario's reference: (min h_ref over plant steps, heading errors)."""
    scenario = load_scenario(SCENARIOS / "klaf_mpc_crosswind_no_observer.toml", overrides)
    parts = build_parts(scenario)
    controller = build_controller(parts)
    plant = UnicyclePlant(parts.aircraft.model, dt=0.01, disturbance=np.array(scenario.disturbance.force))
    plant.reset(Pose(STATE_198[0], STATE_198[1], STATE_198[4]))
    plant._x = STATE_198.copy()  # mid-route: moving, turning
    t, x, h_ref, heading = 198.0, STATE_198.copy(), [], []
    for _ in range(int(round(seconds / controller.dt))):
        u, _ = controller.make_step(t, x)
        heading.append(wrap_angle(x[4] - parts.reference.sample(t).theta))
        for _ in range(10):
            state = plant.step(u)
            t = round(t + plant.dt, 9)
            e = state.x[:2] - parts.reference.sample(t).p
            h_ref.append(0.5 * (parts.scenario.controller.w**2 - e @ e))
        x = state.x
    return min(h_ref), np.array(heading)


def test_one_linearisation_lags_the_converged_solve_and_leaves_the_corridor():
    h_lin, heading_lin = _window([])
    h_sqp, heading_sqp = _window(["controller.sqp_iterations=20"])
    assert h_lin < -5.0  # measured −7.58 (≈ 8.9 m from p_ref(t), w = 8)
    assert h_sqp > 4.0  # measured +4.91
    assert heading_sqp.max() > 1.5  # the converged solve turns the nose into the wind (1.75 rad off) ...
    assert heading_lin.max() < 0.9  # ... the single linearisation never does,
    assert heading_lin.min() < -1.5  # and turns downwind instead


def test_ipopt_agrees_with_the_converged_sqp():
    pytest.importorskip("casadi", reason="CasADi (pip install -e '.[nlp]') runs the nonlinear MPC-CBF")
    h_nlp, heading_nlp = _window(['controller.solver="ipopt"'])
    assert h_nlp > 4.0 and heading_nlp.max() > 1.5  # measured +4.95, 1.75 rad


@pytest.mark.parametrize("force_min, safe", [(0.0, False), (-3.0, True)], ids=["paper_bounds", "braking_bounds"])
def test_without_a_brake_a_tailwind_carries_the_vehicle_ahead_of_its_reference(tmp_path, force_min, safe):
    """200 m westbound on runway 28 with the paper's 1.5 N westward force behind it, N = 60: with u_F ≥ 0 the
    error is the along-track lead (measured 17.9 m, min h_ref −128); with a brake it stays inside (lead 5.3 m)."""
    path = tmp_path / "tailwind.toml"
    path.write_text(
        'name = "tailwind"\nairport = "KLAF"\n'
        "[route]\nline = [[-531.9, 70.3], [-728.9, 105.0]]\nspeed = 3.0\n"
        f"[model]\nforce_min = {force_min}\nforce_max = 3.0\n"
        "[controller]\nhorizon = 60\n"
        "[disturbance]\nforce = [-1.5, 0.0]\n"
    )
    m = run_scenario(load_scenario(path), tmp_path / "out", progress=False, plots=False).metrics
    assert m["reached_goal"]
    w = 8.0
    if safe:
        assert m["min_h_ref"] >= 0.0 and m["max_along_track_lead_m"] < w
    else:
        assert m["max_along_track_lead_m"] > 1.5 * w  # the whole violation is explained by the lead
        assert m["min_h_ref"] < 0.0
