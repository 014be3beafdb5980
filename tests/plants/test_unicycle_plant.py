"""The unicycle plant: the model's dynamics at the plant's rate, with the disturbance the controller does not know."""

import numpy as np
import pytest

from taxitest.dynamics import ModelParams, rk4_step
from taxitest.interfaces import ActuatorPlant, Pose
from taxitest.plants.unicycle import UnicyclePlant

MODEL = ModelParams()


def test_reset_sets_pose_and_speed_along_heading():
    plant = UnicyclePlant(MODEL, dt=0.01)
    state = plant.reset(Pose(3.0, 4.0, np.pi / 2, 2.0))
    np.testing.assert_allclose(state.x, [3.0, 4.0, 0.0, 2.0, np.pi / 2, 0.0], atol=1e-12)
    assert state.t == 0.0


def test_step_is_the_shared_rk4_model_with_the_disturbance():
    plant = UnicyclePlant(MODEL, dt=0.01, disturbance=(0.0, -1.5))
    state = plant.reset(Pose(0.0, 0.0, 0.0, 3.0))
    x = state.x
    for _ in range(5):
        state = plant.step([1.0, 0.2])
        x = rk4_step(x, [1.0, 0.2], 0.01, MODEL, (0.0, -1.5))
    np.testing.assert_allclose(state.x, x)
    assert state.t == pytest.approx(0.05)
    assert state.raw["d_y"] == -1.5


def test_crosswind_drifts_a_coasting_vehicle_to_its_terminal_side_speed():
    plant = UnicyclePlant(MODEL, dt=0.01, disturbance=(0.0, -1.5))
    plant.reset(Pose(0.0, 0.0, 0.0, 0.0))
    for _ in range(6000):
        state = plant.step([0.0, 0.0])
    assert state.x[3] == pytest.approx(-1.5 / MODEL.friction, rel=1e-3)  # d / f0 [m/s]


def test_command_is_clipped_to_the_actuator_limits():
    plant = UnicyclePlant(MODEL, dt=0.01)
    plant.reset(Pose(0.0, 0.0, 0.0))
    state = plant.step([100.0, -100.0])
    assert state.raw["u_F_applied"] == MODEL.force_max
    assert state.raw["u_tau_applied"] == MODEL.torque_min


def test_bad_dt_is_rejected():
    with pytest.raises(ValueError):
        UnicyclePlant(MODEL, dt=0.0)


def test_it_takes_force_and_torque_only_and_closes():
    plant = UnicyclePlant(MODEL, dt=0.01)
    assert not isinstance(plant, ActuatorPlant)  # the HIL server sends it u, never actuator positions
    plant.reset(Pose(1.0, 2.0, 0.0))
    plant.close()
    assert plant.reset(Pose(3.0, 4.0, 0.0)).x[:2].tolist() == [3.0, 4.0]
