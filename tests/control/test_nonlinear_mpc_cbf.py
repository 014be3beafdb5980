"""The nonlinear MPC-CBF (CasADi + IPOPT) against the convex one, and its own contracts."""

import os

import numpy as np
import pytest

from taxitest.aircraft import ModelParams
from taxitest.control.mpc_cbf import MpcCbf
from taxitest.dynamics import rk4_step
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference

# an optional extra that `make test` installs: skipped without it, failed under CI (tests/conftest.py)
pytest.importorskip("casadi", reason="CasADi (pip install -e '.[nlp]') runs the nonlinear MPC-CBF")

from taxitest.control.nonlinear_mpc_cbf import NonlinearMpcCbf  # noqa: E402

MODEL = ModelParams(max_yaw_rate=0.6, force_min=-3.0, force_max=3.0)
LINE = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)


@pytest.mark.parametrize("obstacles", [[], [Obstacle("beside", (12.0, 9.0))]], ids=["free", "obstacle"])
def test_convex_and_nonlinear_agree_where_the_linearisation_is_nearly_exact(obstacles):
    """Straight line, no wind, a small offset: one linearisation (three rounds on the first step) is within
    1e-3 of IPOPT's first input, SQP to convergence within 1e-6: the same problem, solved twice."""
    x = np.array([0.0, 0.5, 2.5, 0.0, 0.05, 0.0])
    nonlinear = NonlinearMpcCbf(MODEL, LINE, obstacles, horizon=20)
    u_nl, info = nonlinear.make_step(0.0, x)
    assert info.status == "optimal" and info.feasible
    u_lin = MpcCbf(MODEL, LINE, obstacles, horizon=20).make_step(0.0, x)[0]
    u_sqp = MpcCbf(MODEL, LINE, obstacles, horizon=20, sqp_iterations=50, sqp_tolerance=1e-9).make_step(0.0, x)[0]
    assert np.max(np.abs(u_lin - u_nl)) < 1e-3
    assert np.max(np.abs(u_sqp - u_nl)) < 1e-6
    assert abs(u_nl[1]) > 0.1  # it does steer back to the line, so the agreement is not about zeros


def test_plan_is_a_trajectory_of_the_model_and_rows_are_the_exact_conditions():
    obstacles = [Obstacle("near", (14.0, 8.5))]
    mpc = NonlinearMpcCbf(MODEL, LINE, obstacles, horizon=15)
    x = np.array([0.0, 3.0, 2.0, 1.0, 0.5, 0.0])
    u, info = mpc.make_step(0.0, x)
    plan_x, plan_u = mpc.predicted()
    np.testing.assert_allclose(rk4_step(plan_x[:-1], plan_u, mpc.dt, MODEL), plan_x[1:], atol=1e-7)
    rows = mpc.cbf_rows()
    times = mpc.dt * np.arange(15)
    for j, barrier in enumerate(mpc.barriers):
        exact = barrier.condition_value(plan_x[:-1], plan_u, times, MODEL)
        np.testing.assert_allclose(rows[j], exact, rtol=1e-9, atol=1e-9)
    assert info.iterations > 0


def test_built_once_and_warm_started_from_the_shifted_plan(monkeypatch):
    import taxitest.control.nonlinear_mpc_cbf as module

    built = []
    real = module.ca.nlpsol
    monkeypatch.setattr(module.ca, "nlpsol", lambda *args, **kw: built.append(args[0]) or real(*args, **kw))
    mpc = NonlinearMpcCbf(MODEL, LINE, horizon=10)
    x = np.array([0.0, 0.5, 2.5, 0.0, 0.05, 0.0])
    first = mpc.make_step(0.0, x)[1].iterations
    for k in range(1, 4):
        plan_x, _ = mpc.predicted()
        later = mpc.make_step(0.1 * k, plan_x[1])[1].iterations  # the plant did what the plan said
        assert later < first
    assert built == ["mpc_cbf"]


def test_failed_solve_follows_the_same_policy_as_the_convex_controller():
    mpc = NonlinearMpcCbf(MODEL, LINE, horizon=10)
    mpc.make_step(0.0, np.zeros(6))
    spinning = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])  # |ω| ≫ ω_max: the bounds cannot be met
    u, info = mpc.make_step(0.1, spinning)
    assert not info.feasible and info.status.endswith(":previous_plan")
    for k in range(12):
        u, info = mpc.make_step(0.2 + 0.1 * k, spinning)
    assert info.status.endswith(":brake")
    assert u[0] == MODEL.force_min and u[1] < 0.0


def test_spare_obstacle_rows_change_nothing():
    obstacles = [Obstacle("o", (15.0, 8.0))]
    x = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    exact = NonlinearMpcCbf(MODEL, LINE, obstacles, horizon=10).make_step(0.0, x)[0]
    spare = NonlinearMpcCbf(MODEL, LINE, obstacles, horizon=10, max_obstacles=3).make_step(0.0, x)[0]
    np.testing.assert_allclose(exact, spare, atol=1e-7)


def test_discrete_cbf_rows_agree_with_the_convex_controller_converged():
    obstacles = [Obstacle("near", (14.0, 8.5))]
    x = np.array([0.0, 2.0, 2.5, 0.5, 0.2, 0.0])
    u_nl = NonlinearMpcCbf(MODEL, LINE, obstacles, horizon=15, discrete_cbf=True).make_step(0.0, x)[0]
    u_sqp = MpcCbf(MODEL, LINE, obstacles, horizon=15, discrete_cbf=True, sqp_iterations=50,
                   sqp_tolerance=1e-9).make_step(0.0, x)[0]
    assert np.max(np.abs(u_sqp - u_nl)) < 1e-6


def test_ctrl_c_inside_ipopt_stops_the_run():
    """CasADi would swallow a SIGINT during the solve as a failed step and the run would go on."""
    import signal
    import threading

    mpc = NonlinearMpcCbf(MODEL, LINE, horizon=30)
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        for k in range(2000):
            mpc.make_step(0.1 * k, np.array([0.3 * k, 0.5, 3.0, 0.0, 0.05, 0.0]))
    timer.cancel()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
