"""The safety monitor: known barrier values, and values that are not finite count as violations."""

import math

import numpy as np

from taxitest.obstacles import Obstacle
from taxitest.reference import Reference
from taxitest.safety_monitor import SafetyMonitor

REF = Reference.straight((0.0, 0.0), (20.0, 0.0), 2.0)


def test_known_values_and_no_obstacles_stated_as_none():
    monitor = SafetyMonitor(REF, (), 8.0)
    j = monitor.judge([0.0, 1.0], [[0.0, 3.0], [2.0, 9.0]])
    assert np.allclose(j.h_ref, [0.5 * (64 - 9), 0.5 * (64 - 81)])
    assert j.h_obs is None and j.h_obs_min is None and j.finite
    assert list(j.unsafe) == [False, True]


def test_smallest_over_obstacles():
    obs = (Obstacle("a", (10.0, 3.0), safe_distance=2.0), Obstacle("b", (0.0, 5.0), safe_distance=1.0))
    j = SafetyMonitor(REF, obs, 8.0).judge([0.0], [[0.0, 0.0]])
    assert math.isclose(j.h_obs_min, min(0.5 * (109 - 4), 0.5 * (25 - 1)))


def test_a_nan_safe_distance_is_a_violation_not_a_pass():
    # the repro: Δ = NaN made every h_obs NaN, which `h < 0` let through as safe
    obs = (Obstacle("o", (10.0, 0.0), safe_distance=math.nan),)
    j = SafetyMonitor(REF, obs, 8.0).judge([0.0, 5.0], [[0.0, 0.0], [10.0, 0.09]])
    assert not j.finite and j.unsafe.all() and math.isnan(j.h_obs_min)


def test_a_nan_or_infinite_position_is_a_violation():
    j = SafetyMonitor(REF, (), 8.0).judge([0.0, 0.1, 0.2], [[0.0, 0.0], [math.nan, 0.0], [math.inf, 0.0]])
    assert not j.finite and list(j.unsafe) == [False, True, True]


def test_a_nan_corridor_width_is_a_violation():
    j = SafetyMonitor(REF, (), math.nan).judge([0.0], [[0.0, 0.0]])
    assert not j.finite and j.unsafe.all()


def test_evaluate_keeps_its_contract():
    h_ref, h_obs, ref = SafetyMonitor(REF, (), 8.0).evaluate([0.0], [[0.0, 1.0]])
    assert h_obs[0] == math.inf and math.isclose(h_ref[0], 31.5)


def test_the_margin_judged_with_the_states_is_robustness_from_the_same_closest_approaches():
    """The runner takes the campaigns' margin from judge(margin=True): it must be robustness() exactly, including
    an obstacle that passes through the aircraft between two states and a NaN position (−inf)."""
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 2.0)
    fast = Obstacle("fast", (-5.0, 3.0), velocity=(100.0, 0.0), safe_distance=2.0)  # crosses p between states
    monitor = SafetyMonitor(ref, [Obstacle("o", (30.0, 6.0), safe_distance=4.0), fast], w=8.0)
    t = np.arange(5) * 0.1
    p = np.column_stack([2.0 * t, 3.0 + 0.0 * t])
    broken = np.where(t[:, None] > 0.25, np.nan, p)
    for positions, after in ((p, (0.5, np.array([1.0, 3.0]))), (p, None), (broken, None)):
        judged = monitor.judge(t, positions, trajectory=True, after=after, margin=True)
        alone = monitor.robustness(t, positions, judged.ref.p, trajectory=True, after=after)
        assert np.array_equal(judged.margin, alone)
    assert judged.margin[-1] == -math.inf and monitor.judge(t, p).margin is None
    stepped = monitor.judge(t, p, trajectory=True, margin=True).margin
    at_states = monitor.robustness(t, p, monitor.reference.sample(t).p)
    assert stepped[0] < at_states[0] - 1.0  # the fast obstacle's pass between the first two states counts


def test_each_steps_obstacle_value_is_its_least_over_the_step():
    """judge(trajectory=True) against a brute force: each step's relative motion sampled finely, per obstacle."""
    rng = np.random.default_rng(5)
    obs = [Obstacle("a", (20.0, 5.0), velocity=(-30.0, 4.0), safe_distance=3.0),
           Obstacle("b", (5.0, -4.0), velocity=(8.0, 9.0), safe_distance=2.0)]
    monitor = SafetyMonitor(Reference.straight((0.0, 0.0), (100.0, 0.0), 2.0), obs, 8.0)
    t = np.arange(8) * 0.1
    p = np.column_stack([20.0 * t, np.sin(t)]) + rng.normal(scale=0.5, size=(8, 2))
    after = (0.8, p[-1] + 0.1)
    h_obs = monitor.judge(t, p, trajectory=True, after=after).h_obs
    times, points, f = np.append(t, after[0]), np.vstack([p, after[1]]), np.linspace(0.0, 1.0, 4001)[:, None]
    want = []
    for i in range(len(t)):
        least = np.inf
        for ob in obs:
            r0, r1 = points[i] - ob.position(times[i]), points[i + 1] - ob.position(times[i + 1])
            least = min(least, 0.5 * (np.min(np.sum((r0 + f * (r1 - r0)) ** 2, axis=-1)) - ob.safe_distance**2))
        want.append(least)
    assert np.all(h_obs <= np.array(want) + 1e-9) and np.allclose(h_obs, want, atol=1e-3)


def test_the_least_values_from_the_judged_floats_are_the_arrays_least_and_a_list_of_pairs_judges_alike():
    # The runner reads h_ref_min, h_obs_min, margin_min and unsafe_count (taken from judge()'s floats) and passes
    # the hold's positions as a list of (x, y) pairs: the same numbers as the arrays' reductions and an array input.
    rng = np.random.default_rng(11)
    ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 2.0)
    obstacles = [Obstacle("o", (30.0, 6.0), velocity=(-3.0, 0.5), safe_distance=4.0)]
    for obs in ((), obstacles):
        monitor = SafetyMonitor(ref, obs, w=8.0)
        for case in range(60):
            t = 0.1 * case + np.arange(11) * 0.01
            p = np.column_stack([2.0 * t, rng.normal(scale=6.0, size=11)])
            if case % 7 == 3:
                p[case % 11, case % 2] = (math.nan, math.inf, -math.inf)[case % 3]
            after = (t[-1] + 0.01, p[-1] + 0.02)
            pairs = [tuple(row) for row in p.tolist()]
            a = monitor.judge(t, p, trajectory=True, after=after, margin=True)
            b = monitor.judge(t, pairs, trajectory=True, after=after, margin=True)
            for x, y in ((a.h_ref, b.h_ref), (a.h_obs, b.h_obs), (a.margin, b.margin), (a.unsafe, b.unsafe)):
                assert np.array_equal(x, y, equal_nan=True) if x is not None else y is None
            assert a.finite == b.finite and a.finite == (case % 7 != 3)
            assert np.array_equal(b.h_ref_min, float(a.h_ref.min()), equal_nan=True)
            if obs:
                assert np.array_equal(b.h_obs_min, float(a.h_obs.min()), equal_nan=True)
            assert b.margin_min == (float(a.margin.min()) if a.finite else -math.inf)
            assert b.unsafe_count == np.count_nonzero(a.unsafe)
