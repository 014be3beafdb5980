"""Predictions of the others: Hermite pieces through a broadcast plan, constant velocity, standing still."""

import dataclasses

import numpy as np
import pytest

from taxitest.aircraft import ModelParams
from taxitest.barriers import obstacle_barrier
from taxitest.traffic.prediction import MovingObstacle, Plan, PlanFeed


def quadratic(t):
    """p = p0 + v0 t + ½ a t²: a cubic Hermite through samples of it is exact."""
    a, v0, p0 = np.array([0.4, -0.2]), np.array([3.0, 1.0]), np.array([10.0, -5.0])
    t = np.asarray(t, dtype=float)[..., None]
    return p0 + v0 * t + 0.5 * a * t * t, v0 + a * t, np.broadcast_to(a, t.shape[:-1] + (2,))


def test_a_plan_sampled_from_a_constant_acceleration_motion_is_reproduced_exactly():
    tk = np.arange(0.0, 2.01, 0.1)
    p, v, _ = quadratic(tk)
    ob = MovingObstacle("b", 20.0, PlanFeed(Plan(tk, p, v)))
    t = np.random.default_rng(0).uniform(0.0, 2.0, 200)
    pos, vel, acc = ob.motion(t)
    p_true, v_true, a_true = quadratic(t)
    np.testing.assert_allclose(pos, p_true, atol=1e-12)
    np.testing.assert_allclose(vel, v_true, atol=1e-12)
    np.testing.assert_allclose(acc, a_true, atol=1e-9)


def test_past_its_end_a_plan_continues_at_its_last_velocity_and_before_it_at_its_first():
    tk = np.array([1.0, 2.0])
    plan = Plan(tk, np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0]]))
    ob = MovingObstacle("b", 20.0, PlanFeed(plan))
    np.testing.assert_allclose(ob.position([4.0, 0.0]), [[3.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(ob.acceleration_at([4.0, 0.0]), 0.0)


def test_constant_velocity_and_standing():
    ob = MovingObstacle("b", 20.0, PlanFeed(Plan.constant_velocity(10.0, (5.0, 5.0), (2.0, -1.0))))
    np.testing.assert_allclose(ob.position(12.5), [10.0, 2.5])
    np.testing.assert_allclose(ob.velocity_at(np.array([0.0, 30.0])), [[2.0, -1.0], [2.0, -1.0]])
    wider = dataclasses.replace(ob, safe_distance=25.0)  # as the controller's margin makes it: same feed
    ob.feed.update(Plan.standing(3.0, (1.0, 2.0)))
    np.testing.assert_allclose(wider.position(np.array([0.0, 100.0])), [[1.0, 2.0], [1.0, 2.0]])
    np.testing.assert_allclose(ob.velocity_at(7.0), [0.0, 0.0])


def test_a_plan_from_an_mpc_prediction_takes_positions_and_velocities():
    states = np.array([[0, 0, 1, 0, 0, 0], [0.1, 0, 1, 0, 0, 0]], dtype=float)
    plan = Plan.from_states([5.0, 5.1], states)
    np.testing.assert_allclose(plan.p, [[0, 0], [0.1, 0]])
    np.testing.assert_allclose(plan.v, [[1, 0], [1, 0]])


def test_the_obstacle_barrier_on_a_moving_obstacle_has_consistent_derivatives():
    """ḣ of the HOCBF equals dh/dt along a motion, with the obstacle moving on a curved plan."""
    tk = np.linspace(0.0, 3.0, 31)
    pk = np.column_stack([20 * np.cos(tk / 2), 20 * np.sin(tk / 2)])
    vk = np.column_stack([-10 * np.sin(tk / 2), 10 * np.cos(tk / 2)])
    barrier = obstacle_barrier(MovingObstacle("b", 15.0, PlanFeed(Plan(tk, pk, vk))))
    x = np.array([1.0, 2.0, 1.5, -0.5, 0.3, 0.0])
    t, h = 1.23, 1e-6
    moved = x.copy()
    moved[:2] += x[2:4] * h
    fd = (barrier.h(moved, t + h) - barrier.h(x, t)) / h
    assert barrier.h_dot(x, t) == pytest.approx(fd, rel=1e-5)
    u = np.array([0.7, 0.0])
    params = ModelParams()
    accel = -params.friction / params.mass * x[2:4] + u[0] / params.mass * np.array([np.cos(x[4]), np.sin(x[4])])
    nxt = x.copy()
    nxt[:2] += x[2:4] * h
    nxt[2:4] += accel * h
    fd2 = (barrier.h_dot(nxt, t + h) - barrier.h_dot(x, t)) / h
    assert barrier.h_ddot(x, u, t, params) == pytest.approx(fd2, rel=1e-4)


def test_answers_follow_the_feed_even_for_the_same_times():
    feed = PlanFeed(Plan.constant_velocity(0.0, (0.0, 0.0), (1.0, 0.0)))
    ob = MovingObstacle("b", 10.0, feed)
    t = np.array([1.0, 2.0])
    np.testing.assert_allclose(ob.position(t), [[1.0, 0.0], [2.0, 0.0]])
    feed.update(Plan.standing(0.0, (5.0, 5.0)))
    np.testing.assert_allclose(ob.position(t), [[5.0, 5.0], [5.0, 5.0]])
    got = ob.position(t)
    got[0, 0] = 99.0  # a caller changing its copy does not change the next answer
    np.testing.assert_allclose(ob.position(t), [[5.0, 5.0], [5.0, 5.0]])
