"""What the MPC says about slack: the applied input's rows (k = 0) apart from the prediction's (k ≥ 1), each in the
rows' own units [m²/s²], the convex and the nonlinear controller alike; PID-CBF's filter has the applied one only."""

import numpy as np
import pytest

from taxitest.control.mpc_cbf import MpcCbf
from taxitest.control.mpc_parts import physical_slack
from taxitest.control.pid_cbf import PidCbf
from taxitest.dynamics import ModelParams
from taxitest.reference import Reference

MODEL = ModelParams(max_yaw_rate=0.6)
LINE = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)


def _controller(which: str):
    if which == "convex":
        return MpcCbf
    pytest.importorskip("casadi", reason="CasADi (pip install -e '.[nlp]') runs the nonlinear MPC-CBF")
    from taxitest.control.nonlinear_mpc_cbf import NonlinearMpcCbf

    return NonlinearMpcCbf


def _state(y: float, theta: float, speed: float = 2.7) -> np.ndarray:
    return np.array([0.0, y, speed * np.cos(theta), speed * np.sin(theta), theta, 0.0])


@pytest.mark.parametrize("which", ["convex", "nonlinear"])
def test_inside_the_corridor_heading_out_only_the_prediction_needs_slack(which):
    """6 m off a w = 8 m corridor, 69° away at 2.7 m/s: the first input can meet its row, the later steps cannot
    turn back in time. The slack is the rows' violation in their own units: the L1 penalty makes it exact."""
    mpc = _controller(which)(MODEL, LINE, horizon=20)
    _, info = mpc.make_step(0.0, _state(6.0, 1.2))
    rows = mpc.cbf_rows()  # unscaled, without slack: (barriers, N)
    assert info.status == "optimal" and not info.feasible
    assert info.slack_applied == 0.0 and rows[:, 0].min() > 0.0
    assert info.slack > 1000.0 and info.slack == pytest.approx(-rows[:, 1:].min(), rel=1e-6)


@pytest.mark.parametrize("which", ["convex", "nonlinear"])
def test_outside_the_corridor_the_applied_input_needs_slack(which):
    """9 m off, beyond w: no input keeps the first step's row; measured 1306.6 m²/s² in both controllers."""
    mpc = _controller(which)(MODEL, LINE, horizon=20)
    _, info = mpc.make_step(0.0, _state(9.0, 1.2))
    rows = mpc.cbf_rows()
    assert not info.feasible and info.slack_applied == pytest.approx(-rows[:, 0].min(), rel=1e-6)
    assert info.slack_applied == pytest.approx(1306.6, abs=0.1)
    assert info.slack == pytest.approx(-rows[:, 1:].min(), rel=1e-6) and info.slack > info.slack_applied


@pytest.mark.parametrize("which", ["convex", "nonlinear"])
def test_on_the_line_no_row_needs_slack(which):
    _, info = _controller(which)(MODEL, LINE, horizon=10).make_step(0.0, _state(0.0, 0.0, 3.0))
    assert info.feasible and info.slack == 0.0 and info.slack_applied == 0.0


def test_physical_slack_divides_the_row_factor_back_and_ignores_the_solvers_tolerance():
    slack = np.array([[2.0, 0.0, 3e-7], [0.0, 5.0, 0.5]])  # scaled rows' slack, (barriers, N)
    factor = np.array([[0.25, 1.0, 1e-4], [1.0, 0.5, 1.0]])  # row_scale of each row
    assert physical_slack(slack, factor) == (8.0, 10.0)  # 3e-7 / 1e-4 would read 3e-3: below SLACK_TOL, none
    assert physical_slack(np.zeros((0, 4)), np.ones((0, 4))) == (0.0, 0.0)


def test_pid_cbf_reports_its_remaining_violation_as_the_applied_inputs_slack():
    """Outside the corridor and driving away at full speed, no force in the bounds meets the corridor row."""
    pid = PidCbf(ModelParams(force_min=-0.5, force_max=0.5), LINE)
    _, info = pid.make_step(0.0, _state(9.5, 1.4, 5.0))
    assert not info.feasible and info.slack_applied > 0.0 and info.slack == 0.0
