"""The adapter's maps and inner-loop decisions, on the calibrated c172p numbers (no JSBSim needed)."""

import math

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.errors import InputError
from taxitest.plants.adapter import Adapter, MonotoneMap
from taxitest.plants.jsbsim_plant import JsbsimConfig, adapter_params

DT = 1.0 / 120.0


@pytest.fixture(params=["c172p", "737"])
def params(request):
    ac = load_aircraft(request.param)
    return adapter_params(ac, JsbsimConfig.from_dict(ac.jsbsim, request.param))


def test_maps_are_monotone_and_saturate(params):
    for m in (params.thrust_accel, params.brake_decel):
        xs = np.linspace(-0.5, 1.5, 201)
        ys = [m(x) for x in xs]
        assert np.all(np.diff(ys) >= 0)
        assert m(-1.0) == m.ys[0] and m(2.0) == m.ys[-1]
        assert m.inverse(m.ys[-1] + 10) == 1.0 and m.inverse(m.ys[0] - 10) == m.xs[0]
        for x in (0.15, 0.45, 0.9):
            assert m.inverse(m(x)) == pytest.approx(x)


def test_map_rejects_non_monotone_table():
    with pytest.raises(InputError, match="strictly increasing"):
        MonotoneMap((0.0, 0.5, 1.0), (0.2, 0.1, 0.3))


def test_standstill_holds_brakes_without_throttle(params):
    adapter = Adapter(params, DT)
    out = adapter.step(np.array([0.0, 0.0]), speed=0.0, omega=0.0)
    assert out.throttle == 0.0 and out.brake == params.hold_brake


def test_forward_command_at_rest_opens_throttle_from_feedforward(params):
    adapter = Adapter(params, DT)
    a = 0.5
    out = adapter.step(np.array([a, 0.0]), speed=0.0, omega=0.0)
    expected = params.thrust_accel.inverse(a + params.resistance[0])
    assert out.brake == 0.0
    assert out.throttle == pytest.approx(expected, abs=0.01)  # feedback adds k_u a dt


def test_deceleration_command_brakes_and_saturates(params):
    adapter = Adapter(params, DT)
    u = 5.0  # u_F = f0 u − 0.5: the model decelerates at 0.5 m/s² (any f0)
    gentle = adapter.step(np.array([params.model.friction * u - 0.5, 0.0]), speed=u, omega=0.0)
    assert gentle.a_model == pytest.approx(-0.5 / params.model.mass)
    adapter.reset(5.0, 0.0)
    hard = adapter.step(np.array([-100.0, 0.0]), speed=5.0, omega=0.0)
    assert gentle.throttle == 0.0 and 0.0 < gentle.brake < hard.brake
    assert hard.brake == 1.0


def test_steering_inverts_the_bicycle_model_with_jsbsim_sign(params):
    adapter = Adapter(params, DT)
    u, w = 3.0, 0.05
    adapter.reset(u, w)  # ω_ref starts at the measured ω, so no feedback term acts
    out = adapter.step(np.array([0.0, 0.0]), speed=u, omega=w)
    delta = math.atan(w * (params.wheelbase + params.understeer * u * u) / u)
    assert out.steer_cmd == pytest.approx(-delta / params.max_steer, rel=1e-6)  # left turn = negative command
    adapter.reset(u, 0.0)
    for _ in range(600):
        out = adapter.step(np.array([0.0, 50.0]), speed=u, omega=0.0)
    assert out.omega_ref == pytest.approx(params.model.max_yaw_rate) and out.steer_cmd == -1.0


def test_yaw_reference_integrates_the_torque_command(params):
    adapter = Adapter(params, DT)
    adapter.reset(3.0, 0.0)
    for _ in range(12):
        out = adapter.step(np.array([0.0, 0.1]), speed=3.0, omega=0.0)
    assert out.omega_ref == pytest.approx(min(0.1 * 12 * DT / params.model.yaw_inertia, params.model.max_yaw_rate))


def test_yaw_lead_steers_for_where_the_lagging_yaw_rate_must_go(params):
    """δ_ff is the bicycle inverse of ω_ref + c_τ u u_τ / I: a first-order yaw lag then follows the ramp."""
    assert params.yaw_lag > 0.0  # calibrated c_τ reaches the adapter
    adapter = Adapter(params, DT)
    u, w, u_tau = 3.0, 0.02, 0.1
    adapter.reset(u, w)
    out = adapter.step(np.array([0.0, u_tau]), speed=u, omega=w)
    w_ref = w + u_tau * DT / params.model.yaw_inertia
    w_ff = w_ref + params.yaw_lag * u * u_tau / params.model.yaw_inertia
    delta = math.atan(w_ff * (params.wheelbase + params.understeer * u * u) / u) + params.yaw_gain * (w_ref - w)
    assert out.steer_cmd == pytest.approx(-delta / params.max_steer, rel=1e-6)
    tau = params.yaw_lag * u  # the aircraft's yaw: a first-order lag τ on the bicycle model's steady rate
    adapter.reset(u, 0.0)
    omega = 0.0
    for _ in range(12):  # one 0.1 s hold of a constant yaw acceleration
        out = adapter.step(np.array([0.0, u_tau]), speed=u, omega=omega)
        delta = -out.steer_cmd * params.max_steer
        steady = u * math.tan(delta) / (params.wheelbase + params.understeer * u * u)
        omega += (steady - omega) * DT / tau
    assert omega == pytest.approx(out.omega_ref, rel=0.1)  # without the lead it trails by τ u_τ (~3x ω_ref)


def test_a_hold_restarts_the_references_when_told_even_with_the_same_command(params):
    """u_ref runs on as the model's prediction within a hold, whatever the command; begin_hold (the runner's
    signal at each control step) restarts it from the measured speed, also for a command equal to the last."""
    adapter = Adapter(params, DT)
    adapter.reset(3.0, 0.0)
    u = np.array([0.3, 0.2])
    for _ in range(12):
        out = adapter.step(u, speed=3.0, omega=0.0)
    a_model = out.a_model
    assert out.u_ref == pytest.approx(3.0 + 12 * a_model * DT) and out.omega_ref == pytest.approx(12 * 0.2 * DT)
    before = out.u_ref
    out = adapter.step(u, speed=2.5, omega=0.05)  # the same command, no new hold: the prediction runs on
    assert out.u_ref == pytest.approx(before + out.a_model * DT) and abs(out.u_ref - 2.5) > 0.1
    adapter.begin_hold()
    out = adapter.step(u, speed=2.5, omega=0.05)  # the same command, a new hold: from the measured state
    assert out.u_ref == pytest.approx(2.5 + out.a_model * DT) and out.omega_ref == pytest.approx(0.05 + 0.2 * DT)
