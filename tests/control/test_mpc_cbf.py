"""MPC-CBF known answers on the unicycle plant, asserted on plant states (not on predictions)."""

import numpy as np
import pytest

from taxitest.control.mpc_cbf import MpcCbf
from taxitest.dynamics import ModelParams
from taxitest.interfaces import Pose
from taxitest.obstacles import Obstacle
from taxitest.plants.unicycle import UnicyclePlant
from taxitest.reference import Reference

MODEL = ModelParams(max_yaw_rate=0.6)
AUTHORS_Q = (1e3, 1e3, 1e3, 1e3, 1e5, 1e3)  # the authors' code weights θ by 10⁵


def _run(controller, reference, *, start=Pose(0.0, 0.0, 0.0, 0.0), wind=(0.0, 0.0), obstacles=(), seconds=None):
    """Closed loop: plant at 0.01 s, controller at its dt. Returns per-plant-step arrays and infos."""
    plant = UnicyclePlant(MODEL, dt=0.01, disturbance=wind)
    state = plant.reset(start)
    hold = int(round(controller.dt / plant.dt))
    seconds = reference.duration if seconds is None else seconds
    xs, h_ref, h_obs, infos = [], [], [], []
    for _ in range(int(round(seconds / controller.dt))):
        u, info = controller.make_step(state.t, state.x)
        infos.append(info)
        for _ in range(hold):
            state = plant.step(u)
            p = state.x[:2]
            xs.append(state.x)
            h_ref.append(0.5 * (8.0**2 - np.sum((p - reference.sample(state.t).p) ** 2)))
            h_obs.append(min([0.5 * (np.sum((p - o.position(state.t)) ** 2) - o.safe_distance**2)
                              for o in obstacles] or [np.inf]))
    return np.array(xs), np.array(h_ref), np.array(h_obs), infos


def test_problem_is_dpp_and_built_once():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, [Obstacle("o", (50.0, 9.0))], horizon=10)
    assert mpc.problem.is_dpp()
    problem = mpc.problem
    mpc.make_step(0.0, np.zeros(6))
    mpc.make_step(0.1, np.zeros(6))
    assert mpc.problem is problem


def test_direct_backend_matches_cvxpy_solve():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    obstacles = [Obstacle("o", (12.0, 6.0))]
    x = np.array([0.0, 1.0, 2.0, 0.1, 0.05, 0.0])
    u = {}
    for backend in ("direct", "cvxpy"):
        mpc = MpcCbf(MODEL, ref, obstacles, horizon=15, backend=backend, solver_options={})
        mpc.make_step(0.0, x)
        u[backend], info = mpc.make_step(0.1, x)
        assert info.status == "optimal"
    np.testing.assert_allclose(u["direct"], u["cvxpy"], atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("input_reference", [False, True])
def test_straight_reference_without_obstacles_or_wind_converges(input_reference):
    """Cross-track error → 0. The paper's cost penalises u itself, so holding 0.9 N against friction
    costs a steady along-track lag (measured 0.21 m); penalising u − u_ref removes it."""
    ref = Reference.straight((0.0, 0.0), (120.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, input_reference=input_reference)
    xs, h_ref, _, infos = _run(mpc, ref, start=Pose(0.0, 2.0, 0.1, 0.0), seconds=30.0)
    t = 0.01 * np.arange(1, len(xs) + 1)
    p_ref = ref.sample(t).p
    error = np.linalg.norm(xs[:, :2] - p_ref, axis=1)
    assert error[0] > 1.9
    assert np.max(np.abs(xs[t > 20.0, 1])) < 0.01  # cross-track
    assert np.max(error[t > 20.0]) < (0.01 if input_reference else 0.3)
    assert h_ref.min() >= 0.0
    assert all(i.status == "optimal" for i in infos)


@pytest.mark.slow
@pytest.mark.parametrize("discrete", [False, True])
def test_obstacle_beside_a_straight_reference_is_passed_at_the_safe_distance(discrete):
    """The authors' placement: 9 m beside the reference, Δ = 10, w = 8: both barriers must hold."""
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    obstacles = [Obstacle("o", (40.0, 9.0), safe_distance=10.0)]
    mpc = MpcCbf(MODEL, ref, obstacles, discrete_cbf=discrete)
    xs, h_ref, h_obs, infos = _run(mpc, ref, obstacles=obstacles)
    assert h_obs.min() >= 0.0
    assert h_ref.min() >= 0.0
    assert np.min(np.linalg.norm(xs[:, :2] - [40.0, 9.0], axis=1)) >= 10.0
    assert any("o" in i.active for i in infos)  # the barrier did the work
    assert xs[-1, 0] > 80.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured: the vehicle stops on the line at x ≈ 35 m, 5 m from the obstacle "
                   "(h_obs ≈ −37 m²): u_F ≥ 0 gives no brake (friction only stops it in v/k = 10 m) and the "
                   "linearised CBF rows give no lateral incentive (the known CBF deadlock), continuous or discrete")
def test_obstacle_on_the_reference_is_avoided_without_the_corridor_barrier():
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    obstacles = [Obstacle("o", (40.0, 0.5), safe_distance=10.0)]
    mpc = MpcCbf(MODEL, ref, obstacles, reference_cbf=False)
    xs, _, h_obs, _ = _run(mpc, ref, obstacles=obstacles)
    assert h_obs.min() >= 0.0
    assert xs[-1, 0] > 60.0  # it got past the obstacle


@pytest.mark.slow
def test_crosswind_pushes_mpc_without_reference_cbf_out_of_the_corridor():
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, q_diag=AUTHORS_Q, reference_cbf=False)
    _, h_ref, _, _ = _run(mpc, ref, wind=(0.0, -1.5))
    assert h_ref.min() < -100.0


@pytest.mark.slow
def test_crosswind_with_reference_cbf_keeps_far_closer_than_without():
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, q_diag=AUTHORS_Q, reference_cbf=True)
    xs, h_ref, _, _ = _run(mpc, ref, wind=(0.0, -1.5))
    assert h_ref.min() > -40.0  # measured ≈ −17 m² (≈ 1 m beyond w); without the barrier < −2000
    assert np.max(np.abs(xs[:, 1])) < 10.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the wind is unknown to the controller and the continuous HOCBF sampled at "
                   "0.1 s has no robustness margin: measured min h_ref ≈ −17 m² (≈ 9 m from p_ref, w = 8)")
def test_crosswind_with_reference_cbf_stays_inside_the_corridor():
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, q_diag=AUTHORS_Q, reference_cbf=True)
    _, h_ref, _, _ = _run(mpc, ref, wind=(0.0, -1.5))
    assert h_ref.min() >= 0.0


def test_failed_solve_is_reported_and_handled_by_the_stated_policy():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, horizon=10)
    mpc.make_step(0.0, np.zeros(6))
    spinning = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])  # |ω| ≫ ω_max: no torque gets it back in 0.1 s
    u, info = mpc.make_step(0.1, spinning)
    assert not info.feasible
    assert info.status.endswith(":previous_plan")
    for k in range(12):
        u, info = mpc.make_step(0.2 + 0.1 * k, spinning)
    assert info.status.endswith(":brake")
    assert u[0] == MODEL.force_min and u[1] < 0.0
    u, info = mpc.make_step(1.5, np.array([4.5, 0.0, 3.0, 0.0, 0.0, 0.0]))  # a sane state again
    assert info.status == "optimal" and info.feasible


def test_bad_options_are_rejected():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    with pytest.raises(ValueError):
        MpcCbf(MODEL, ref, q_diag=(1.0, 2.0))
    with pytest.raises(ValueError):
        MpcCbf(MODEL, ref, backend="nope")
    with pytest.raises(TypeError):
        MpcCbf(MODEL, ref, horizn=10)


def test_measured_heading_is_unwrapped_near_the_reference():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    x = np.array([0.0, 0.5, 1.0, 0.0, 0.1, 0.0])
    turned = x.copy()
    turned[4] += 4 * np.pi
    u = [MpcCbf(MODEL, ref, horizon=10).make_step(0.0, state)[0] for state in (x, turned)]
    np.testing.assert_allclose(u[0], u[1], atol=1e-7)


def test_unused_obstacle_rows_change_nothing():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    obstacles = [Obstacle("o", (15.0, 8.0))]
    x = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    u_exact = MpcCbf(MODEL, ref, obstacles, horizon=10).make_step(0.0, x)[0]
    u_spare = MpcCbf(MODEL, ref, obstacles, horizon=10, max_obstacles=4).make_step(0.0, x)[0]
    np.testing.assert_allclose(u_exact, u_spare, atol=1e-6)


@pytest.mark.slow
def test_oncoming_moving_obstacle_beside_the_reference_is_passed_at_the_safe_distance():
    ref = Reference.straight((0.0, 0.0), (90.0, 0.0), 3.0)
    obstacles = [Obstacle("oncoming", (70.0, 9.0), velocity=(-1.0, 0.0), safe_distance=10.0)]
    mpc = MpcCbf(MODEL, ref, obstacles)
    xs, h_ref, h_obs, infos = _run(mpc, ref, obstacles=obstacles)
    assert h_obs.min() >= 0.0
    assert h_ref.min() >= 0.0
    assert any("oncoming" in i.active for i in infos)


def test_first_step_barrier_rows_equal_the_continuous_conditions_at_the_measured_state():
    """x_0 is pinned to the measurement and the condition is affine in u, so the k = 0 rows are no
    approximation: they equal ψ̇1 + α1 ψ1 of taxitest.barriers at (x, u_0), row scaling undone. The far
    obstacle's row is scaled (value ≫ ROW_SCALE), the near one's and the corridor's are not."""
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    obstacles = [Obstacle("near", (14.0, 8.5)), Obstacle("far", (300.0, 40.0))]
    mpc = MpcCbf(MODEL, ref, obstacles, horizon=12)
    for t, x in ((0.0, [0.0, 1.5, 2.0, 0.3, 0.2, 0.1]), (0.1, [0.3, 1.7, 2.2, 0.4, 0.25, 0.05])):
        x = np.array(x)
        u, info = mpc.make_step(t, x)
        assert info.status == "optimal"
        rows = mpc.cbf_rows()
        assert rows.shape == (3, 12)
        exact = [b.condition_value(x, u, t, MODEL) for b in mpc.barriers]
        np.testing.assert_allclose(rows[:, 0], exact, rtol=1e-9, atol=1e-9)
    assert exact[2] > 100 * 100.0  # the far obstacle's row was scaled


def test_default_is_one_linearisation_per_step_and_the_log_says_so():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, horizon=10, sqp_tolerance=0.0)
    counts = [mpc.make_step(0.1 * k, np.array([0.3 * k, 0.5, 3.0, 0.0, 0.1, 0.0]))[1].iterations for k in range(4)]
    assert counts == [3, 1, 1, 1]  # the first step keeps its three rounds from the rollout


def test_sqp_to_convergence_gives_a_plan_of_the_nonlinear_model():
    """A converged plan is a fixed point of the linearisation: its states follow RK4 of its inputs exactly;
    one linearisation about a straight rollout, on a state that must turn hard, does not."""
    from taxitest.dynamics import rk4_step

    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    x = np.array([0.0, 3.0, 2.0, 1.0, 0.5, 0.0])  # 3 m left, heading 29° off the line
    defects, rounds = {}, {}
    for n in (1, 30):
        mpc = MpcCbf(MODEL, ref, horizon=20, first_iterations=1, sqp_iterations=n, sqp_tolerance=1e-6)
        _, info = mpc.make_step(0.0, x)
        assert info.status == "optimal"
        plan_x, plan_u = mpc.predicted()
        defects[n] = np.max(np.abs(rk4_step(plan_x[:-1], plan_u, mpc.dt, MODEL) - plan_x[1:]))
        rounds[n] = info.iterations
    assert rounds[1] == 1 and 2 < rounds[30] < 30  # stopped by the tolerance, not by the cap
    assert defects[1] > 1e-2
    assert defects[30] < 1e-8


def test_sqp_that_would_cycle_is_damped_into_convergence():
    """4 m off and heading 69° away, the corridor rows need slack; full steps alternate between two plans
    (measured: the plan moves by 5.07 every round); the halved steps converge to a plan of the model."""
    from taxitest.dynamics import rk4_step

    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    x = np.array([0.0, 4.0, 1.0, 2.5, 1.2, 0.0])
    mpc = MpcCbf(MODEL, ref, horizon=20, first_iterations=1, sqp_iterations=100, sqp_tolerance=1e-6)
    _, info = mpc.make_step(0.0, x)
    plan_x, plan_u = mpc.predicted()
    assert info.status == "optimal" and info.slack > 100.0
    assert np.max(np.abs(rk4_step(plan_x[:-1], plan_u, mpc.dt, MODEL) - plan_x[1:])) < 1e-8


def test_bad_sqp_settings_are_rejected():
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    for bad in ({"sqp_iterations": 0}, {"sqp_tolerance": -1.0}, {"sqp_tolerance": float("nan")}):
        with pytest.raises(ValueError):
            MpcCbf(MODEL, ref, **bad)


@pytest.mark.parametrize("discrete", [False, True])
def test_each_step_writes_the_parameters_in_place_and_leaves_spare_rows_zero(discrete):
    """The per-step arrays are views into Clarabel's parameter vector θ (writes land there, no copy), and the
    rows of unused obstacle slots stay zero (only s ≥ 0) with factor 1."""
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
    mpc = MpcCbf(MODEL, ref, [Obstacle("o", (20.0, 6.0))], horizon=8, max_obstacles=3, discrete_cbf=discrete)
    theta = mpc._qp.theta
    rows = ("_g0_p", "_b_p", "_g1_p" if discrete else "_f_p")
    for name in ("_x0_p", "_qxref_p", "_rus_p") + rows:
        assert np.shares_memory(getattr(mpc, name), theta), name
    for name in ("pa", "pb", "c"):
        assert np.shares_memory(mpc._p[name], theta), name
    x = np.array([0.0, 1.0, 2.0, 0.1, 0.05, 0.0])
    _, info = mpc.make_step(0.0, x)
    assert info.feasible
    np.testing.assert_allclose(mpc._x0_p, x, rtol=0, atol=1e-12)  # the measured state (θ unwrapped)
    used = len(mpc.barriers)
    for name in rows:
        assert np.any(getattr(mpc, name)[:used]) and not np.any(getattr(mpc, name)[used:]), name
    assert np.all(mpc._scale[used:] == 1.0)
