"""Actuation: a transport delay of whole plant steps and slew-rate limits, and both plants applying them."""

import math

import numpy as np
import pytest

from taxitest.actuation import Actuation, ActuationSpec
from taxitest.dynamics import ModelParams
from taxitest.interfaces import Pose
from taxitest.plants.unicycle import UnicyclePlant

PARAMS = ModelParams(force_min=-3.0, force_max=3.0)


def test_no_delay_and_no_limits_build_nothing():
    assert Actuation.for_plant(ActuationSpec(), 0.01, (math.inf, math.inf)) is None
    assert ActuationSpec().is_identity


def test_delay_holds_the_initial_value_then_passes_commands_exactly_n_steps_late():
    act = Actuation(3, (math.inf,))
    act.reset((0.5,))
    out = [act.apply((float(k),))[0] for k in range(8)]
    assert out == [0.5, 0.5, 0.5, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_rate_limit_moves_at_most_rate_dt_per_step():
    act = Actuation.for_plant(ActuationSpec(brake_rate=2.0), 0.01, (2.0,))
    act.reset((0.0,))
    out = [act.apply((1.0,))[0] for _ in range(60)]
    assert np.allclose(np.diff([0.0] + out)[:50], 0.02)
    assert out[49] == pytest.approx(1.0) and out[-1] == 1.0


def _run(plant, commands):
    plant.reset(Pose(0.0, 0.0, 0.0))
    return np.array([plant.step(u).x for u in commands])


def test_unicycle_plant_with_a_delay_is_the_plant_without_one_fed_late():
    rng = np.random.default_rng(0)
    commands = [np.array([rng.uniform(-2, 3), rng.uniform(-1, 1)]) for _ in range(300)]
    delayed = _run(UnicyclePlant(PARAMS, dt=0.01, actuation=ActuationSpec(delay_s=0.2)), commands)
    late = _run(UnicyclePlant(PARAMS, dt=0.01), [np.zeros(2)] * 20 + commands[:-20])
    assert np.array_equal(delayed, late)


def test_unicycle_force_rate_limit_shapes_a_step():
    plant = UnicyclePlant(PARAMS, dt=0.01, actuation=ActuationSpec(force_rate=1.0))
    plant.reset(Pose(0.0, 0.0, 0.0))
    applied = [plant.step(np.array([3.0, 0.0])).raw["u_F_applied"] for _ in range(400)]
    assert applied[99] == pytest.approx(1.0) and applied[199] == pytest.approx(2.0) and applied[-1] == 3.0
