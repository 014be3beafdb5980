"""PID-CBF: the paper's nominal law and the exact closed-form QP filter."""

import numpy as np
import pytest

from taxitest.barriers import obstacle_barrier, reference_barrier
from taxitest.control.cbf_filter import CbfFilter
from taxitest.control.pid_cbf import PidCbf, PidGains, PidTracker
from taxitest.dynamics import ModelParams
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference

MODEL = ModelParams()
REF = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)


def test_nominal_law_is_the_papers():
    g = PidGains()
    tracker = PidTracker(REF, g, 0.1)
    x = np.array([1.0, 2.0, 1.0, 0.0, 0.1, 0.0])  # ahead of p_ref(0) = 0 by 1 m, 2 m left
    u = tracker.nominal(0.0, x)
    speed = float(REF.sample(0.0).speed)
    e_f = g.k_s * (speed - 1.0) + g.k_a * 1.0
    assert u[0] == pytest.approx(g.k_pf * e_f + g.k_if * e_f * 0.1)
    e_t = g.k_al * (0.0 - 0.1) - g.k_t * 2.0  # −p_diff × p_θ = 2 for 2 m left of an eastbound line
    assert u[1] == pytest.approx(g.k_pt * e_t)
    u2 = tracker.nominal(0.0, x)
    assert u2[0] == pytest.approx(g.k_pf * e_f + g.k_if * e_f * 0.2)


def test_filter_projects_onto_the_safe_interval_exactly():
    ob = Obstacle("o", (20.0, 0.0), safe_distance=10.0)
    filt = CbfFilter(MODEL, [obstacle_barrier(ob, 1.0, 1.0)])
    x = np.array([9.0, 0.0, 3.0, 0.0, 0.0, 0.0])  # just outside Δ, driving at the obstacle
    a, b = filt.barriers[0].condition(x, 0.0, MODEL)
    assert a[0] < 0  # more force makes it worse
    u, info = filt.certify(x, [4.0, 0.5], 0.0)
    upper = -b / a[0]
    if upper >= MODEL.force_min:
        assert info.feasible and u[0] == pytest.approx(min(4.0, upper))
    else:
        assert not info.feasible and u[0] == MODEL.force_min and info.slack_applied > 0
    assert u[1] == 0.5
    assert info.correction == pytest.approx(np.linalg.norm(u - [4.0, 0.5]))


def test_filter_passes_a_safe_command_unchanged():
    filt = CbfFilter(MODEL, [reference_barrier(REF, 8.0)])
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    u, info = filt.certify(x, [1.0, -0.2], 0.0)
    np.testing.assert_allclose(u, [1.0, -0.2])
    assert info.feasible and info.correction == 0.0 and info.status == "ok"


def test_infeasible_filter_is_reported_never_silent():
    ob = Obstacle("o", (12.0, 0.0), safe_distance=10.0)
    filt = CbfFilter(MODEL, [obstacle_barrier(ob, 10.0, 10.0)])
    x = np.array([5.0, 0.0, 5.0, 0.0, 0.0, 0.0])  # 7 m from it (Δ = 10), closing fast, no brake available
    u, info = filt.certify(x, [3.0, 0.0], 0.0)
    assert not info.feasible and info.status == "infeasible_least_violation"
    assert u[0] == MODEL.force_min and info.slack_applied > 0


def test_pid_cbf_tracks_a_straight_line():
    c = PidCbf(MODEL, REF, [])
    x = np.zeros(6)
    from taxitest.dynamics import rk4_step

    for i in range(200):
        u, info = c.make_step(0.1 * i, x)
        for _ in range(10):
            x = rk4_step(x, u, 0.01, MODEL)
    assert abs(x[1]) < 1e-9 and np.hypot(x[2], x[3]) == pytest.approx(3.0, abs=0.1)
    assert info.feasible
