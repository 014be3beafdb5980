"""The direct Clarabel backend's shortcuts change no result: held parameter values left out of the partial
updates give the plans, inputs and rows of updating every entry, bit for bit."""

import numpy as np
import pytest

from taxitest.control.clarabel_direct import ClarabelQP
from taxitest.control.mpc_cbf import MpcCbf
from taxitest.dynamics import ModelParams, rk4_step
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference

MODEL = ModelParams(force_min=-3.0, force_max=3.0)
REF = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
OBSTACLES = [Obstacle("a", (12.0, 7.0)), Obstacle("b", (25.0, -7.0), velocity=(-0.5, 0.0))]
CASES = {
    "continuous": dict(),
    "continuous_spare_rows": dict(max_obstacles=4),
    "input_reference": dict(input_reference=True),
    "discrete_spare_rows": dict(discrete_cbf=True, max_obstacles=3),
    "no_rows": dict(reference_cbf=False, obstacles=()),
}


def _closed_loop(steps=25, **kw):
    """Each step's input, plan, rows and info of a short closed loop under wind (the plant: the model's RK4)."""
    obstacles = kw.pop("obstacles", OBSTACLES)
    mpc = MpcCbf(MODEL, REF, obstacles, horizon=10, observer_gain=0.3, **kw)
    x = np.array([0.0, 1.5, 2.0, 0.2, 0.1, 0.05])
    out = []
    for k in range(steps):
        u, info = mpc.make_step(0.1 * k, x)
        info.solve_ms = 0.0
        x_plan, u_plan = mpc.predicted()
        rows = mpc.cbf_rows()
        out.append((u, x_plan, u_plan, rows, info))
        x = rk4_step(x, u, 0.1, MODEL, (-1.5, 0.3))
    return mpc, out


@pytest.mark.parametrize("case", CASES)
def test_held_parameters_change_no_bit_of_a_closed_loop(case, monkeypatch):
    held, results = _closed_loop(**CASES[case])
    monkeypatch.setattr(ClarabelQP, "hold", lambda self, held: None)  # every entry in every update
    every, expected = _closed_loop(**CASES[case])
    assert len(held._qp._varying) < len(every._qp._varying)  # something was held
    for (u, x_plan, u_plan, rows, info), (u0, x0, uu0, rows0, info0) in zip(results, expected):
        assert u.tobytes() == u0.tobytes() and x_plan.tobytes() == x0.tobytes() and u_plan.tobytes() == uu0.tobytes()
        assert (rows is None and rows0 is None) or rows.tobytes() == rows0.tobytes()
        assert info == info0
    if held._n_rows:  # the C-ordered copy of the rows' gradients is the parameter view's values
        np.testing.assert_array_equal(held._g0_c, held._g0_p)
        if held.discrete_cbf:
            np.testing.assert_array_equal(held._g1_c, held._g1_p)


def test_hold_comes_before_the_first_solve_only():
    mpc = MpcCbf(MODEL, REF, OBSTACLES[:1], horizon=5)
    mpc.make_step(0.0, np.zeros(6))
    with pytest.raises(RuntimeError):
        mpc._qp.hold({"rus": np.ones(10, dtype=bool)})


@pytest.mark.parametrize("discrete", [False, True])
def test_a_row_gradient_in_a_held_state_entry_stops_the_step(discrete, monkeypatch):
    """The held gradient entries are a property of today's barriers (the continuous condition is free of ω, h of
    all but the position); a barrier that had one would be solved without it, so the step refuses to go on."""
    from taxitest.barriers import BarrierStack

    name = "h_gradient" if discrete else "condition_gradients"
    exact = getattr(BarrierStack, name)

    def with_omega(self, *args, **kwargs):
        out = list(exact(self, *args, **kwargs))
        out[1] = out[1].copy()
        out[1][..., 5] += 1e-3  # ∂/∂ω
        return tuple(out)

    mpc = MpcCbf(MODEL, REF, OBSTACLES, horizon=5, discrete_cbf=discrete)
    x = np.array([0.0, 1.5, 2.0, 0.2, 0.1, 0.05])
    mpc.make_step(0.0, x)  # today's barriers pass
    monkeypatch.setattr(BarrierStack, name, with_omega)
    with pytest.raises(RuntimeError, match="holds at zero"):
        mpc.make_step(0.1, x)
