"""The re-timed reference: holds and late starts warp time only, with consistent derivatives."""

import numpy as np
import pytest

from taxitest.errors import InputError
from taxitest.reference import build_reference
from taxitest.traffic.timing import Hold, RetimedReference

L_SHAPE = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 80.0]])


@pytest.fixture
def base():
    return build_reference(L_SHAPE, turn_radius=10.0, speed=3.0)


def test_without_holds_it_is_the_reference(base):
    t = np.linspace(-5, base.duration + 5, 301)
    a, b = RetimedReference(base).sample(t), base.sample(t)
    for field in ("p", "theta", "velocity", "acceleration", "s", "speed"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-12)
    assert RetimedReference(base).duration == pytest.approx(base.duration)


def test_a_late_start_stands_at_the_start_then_runs_the_original(base):
    ref = RetimedReference(base, start_delay=20.0)
    early = ref.sample(np.array([0.0, 10.0, 19.99]))
    np.testing.assert_allclose(early.p, np.tile(base.sample(0.0).p, (3, 1)))
    np.testing.assert_allclose(early.velocity, 0.0)
    t = np.linspace(20.0, 20.0 + base.duration, 50)
    np.testing.assert_allclose(ref.sample(t).p, base.sample(t - 20.0).p, atol=1e-9)
    assert ref.duration == pytest.approx(base.duration + 20.0)


def test_a_hold_stops_at_its_point_for_its_duration_then_continues(base):
    decel = 0.5
    ref = RetimedReference(base, [Hold(40.0, 12.0)], decel=decel)
    t = np.arange(0.0, ref.duration, 0.01)
    smp = ref.sample(t)
    stopped = np.asarray(smp.speed) < 1e-9
    assert np.asarray(smp.s)[stopped] == pytest.approx(40.0, abs=1e-6)
    assert np.sum(stopped) * 0.01 == pytest.approx(12.0, abs=0.02)
    ramp = 3.0 / decel  # braking from 3 m/s at 0.5 m/s² takes 6 s, and pulling away as long
    assert ref.duration == pytest.approx(base.duration + 12.0 + ramp, abs=1e-6)
    np.testing.assert_allclose(ref.sample(ref.duration).p, base.sample(base.duration).p, atol=1e-6)
    assert np.max(np.asarray(smp.speed)) <= 3.0 + 1e-9
    assert np.all(np.diff(np.asarray(smp.s)) >= -1e-9)  # never backwards


def test_braking_and_pulling_away_at_the_hold_deceleration(base):
    ref = RetimedReference(base, [Hold(40.0, 5.0)], decel=0.5)
    t = np.arange(0.0, 40.0, 0.01)
    smp = ref.sample(t)
    tangent = np.column_stack([np.cos(smp.theta), np.sin(smp.theta)])
    along = np.sum(np.asarray(smp.acceleration) * tangent, axis=1)  # first leg is straight: all of it tangential
    assert along.min() == pytest.approx(-0.5, abs=1e-9)
    assert along.max() == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("holds, delay", [([Hold(40.0, 5.0)], 0.0), ([Hold(30.0, 3.0), Hold(140.0, 8.0)], 7.0),
                                          ([Hold(0.0, 9.0)], 0.0)])
def test_velocity_and_acceleration_are_the_derivatives_of_position(base, holds, delay):
    ref = RetimedReference(base, holds, decel=0.4, start_delay=delay)
    t = np.random.default_rng(1).uniform(0.0, ref.duration, 400)
    h = 1e-5
    p_plus, p_minus = ref.sample(t + h), ref.sample(t - h)
    v_fd = (np.asarray(p_plus.p) - np.asarray(p_minus.p)) / (2 * h)
    a_fd = (np.asarray(p_plus.velocity) - np.asarray(p_minus.velocity)) / (2 * h)
    smooth = np.all(np.abs(a_fd) < 10, axis=1)  # skip samples straddling a kink of the warp or the path
    np.testing.assert_allclose(ref.sample(t).velocity, v_fd, atol=1e-6)
    np.testing.assert_allclose(np.asarray(ref.sample(t).acceleration)[smooth], a_fd[smooth], atol=1e-4)


def test_a_second_hold_at_the_same_point_lengthens_the_first(base):
    ref = RetimedReference(base, [Hold(40.0, 5.0)]).with_hold(Hold(40.0, 3.0))
    assert [h.duration for h in ref.holds] == [8.0]


@pytest.mark.parametrize("kwargs", [{"decel": 0.0}, {"decel": float("nan")}, {"start_delay": -1.0},
                                    {"start_delay": float("inf")}])
def test_bad_timing_is_an_input_error(base, kwargs):
    with pytest.raises(InputError):
        RetimedReference(base, **kwargs)


def test_bad_hold_is_an_input_error(base):
    with pytest.raises(InputError, match="hold"):
        RetimedReference(base, [Hold(10.0, float("nan"))])
