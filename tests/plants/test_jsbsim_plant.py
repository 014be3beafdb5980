"""The JSBSim plant on real JSBSim: start pose, brakes, speed and yaw loops, health status, wind, loading."""

import dataclasses
import math

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.errors import InputError
from taxitest.frames import LocalFrame
from taxitest.interfaces import ActuatorPlant, Actuators, Pose
from taxitest.plants.crosswind import C_SIDE, RHO_SEA_LEVEL, WindSpec
from taxitest.plants.jsbsim_plant import JsbsimPlant

pytestmark = pytest.mark.jsbsim
FRAME = LocalFrame(40.4123, -86.9368, 185.0)  # near KLAF
ELEVATION = 185.0


def plant(name="c172p", **kw):
    return JsbsimPlant(load_aircraft(name), FRAME, ELEVATION, **kw)


def speed_of(x):
    return x[2] * math.cos(x[4]) + x[3] * math.sin(x[4])


def drive(p, state, seconds, v_cmd, w_cmd=0.0, every=12):
    """Outer loops at 10 Hz on the unicycle state, as a controller would: u_F = k(v_cmd − v) + f0 v_cmd."""
    m = p.aircraft.model
    hist = []
    u = np.zeros(2)
    for k in range(int(round(seconds / p.dt))):
        if k % every == 0:
            u_f = np.clip(1.0 * (v_cmd - speed_of(state.x)) + m.friction * v_cmd, m.force_min, m.force_max)
            u_t = np.clip(2.0 * (w_cmd - state.x[5]), m.torque_min, m.torque_max)
            u = np.array([u_f, u_t])
        state = p.step(u)
        assert state.status is None, state.status
        hist.append(state)
    return state, hist


def test_starts_at_the_requested_pose_and_stays_on_its_brakes():
    p = plant()
    pose = Pose(120.0, -40.0, math.radians(100.0))
    s = p.reset(pose)
    assert math.hypot(s.x[0] - pose.x, s.x[1] - pose.y) < 0.5
    assert abs(math.degrees(s.x[4] - pose.theta)) < 0.5
    for _ in range(int(4.0 / p.dt)):
        s = p.step(np.zeros(2))
    assert s.status is None
    assert math.hypot(s.x[0] - pose.x, s.x[1] - pose.y) < 0.05
    assert abs(math.degrees(s.x[4] - pose.theta)) < 0.5
    assert s.raw["brake_left"] == 1.0 and s.raw["brake_right"] == 1.0 and s.raw["throttle"] == 0.0
    for key in ("steer_cmd", "steer_deg", "lat", "lon", "ground_speed", "wow_0", "thrust_n"):
        assert key in s.raw


@pytest.mark.parametrize("name", ["c172p", "737"])
def test_speed_loop_follows_steps_within_ten_percent(name):
    p = plant(name)
    s = p.reset(Pose(0.0, 0.0, 0.3))
    for v_cmd in (3.0, 5.0):
        s, hist = drive(p, s, 15.0, v_cmd)
        tail = [h.raw["speed"] for h in hist[-int(5.0 / p.dt):]]
        assert abs(np.mean(tail) - v_cmd) < 0.1 * v_cmd
        assert max(abs(v - v_cmd) for v in tail) < 0.1 * v_cmd
    throttle = [h.raw["throttle"] for h in hist]
    assert max(throttle) > min(throttle)  # the loop actually moves the throttle


def test_steady_steering_gives_the_bicycle_yaw_rate_at_3_mps():
    p = plant()
    cfg = p.config
    s = p.reset(Pose(0.0, 0.0, 0.0))
    s, _ = drive(p, s, 10.0, 3.0)
    for cmd in (-0.5, -1.0):  # negative command = left turn = positive ω
        rates, speeds = [], []
        for _ in range(int(6.0 / p.dt)):
            err = 3.0 - s.raw["speed"]
            p.override = (min(max(0.05 + 0.5 * err, 0.0), 1.0), min(max(-0.5 * err, 0.0), 1.0), cmd)
            s = p.step(np.zeros(2))
            rates.append(s.x[5])
            speeds.append(s.raw["speed"])
        u, delta = np.mean(speeds[-240:]), math.radians(-s.raw["steer_deg"])
        assert abs(u - 3.0) < 0.3
        predicted = u * math.tan(delta) / cfg.wheelbase  # kinematic bicycle
        assert np.mean(rates[-240:]) == pytest.approx(predicted, rel=0.15)
        with_understeer = u * math.tan(delta) / (cfg.wheelbase + cfg.understeer * u * u)
        assert np.mean(rates[-240:]) == pytest.approx(with_understeer, rel=0.05)
        p.override = None


def test_yaw_rate_loop_holds_a_commanded_rate():
    p = plant()
    s = p.reset(Pose(0.0, 0.0, 0.0))
    s, _ = drive(p, s, 10.0, 3.0)
    s, hist = drive(p, s, 10.0, 3.0, w_cmd=0.15)
    rates = [h.x[5] for h in hist[-240:]]
    assert np.mean(rates) == pytest.approx(0.15, rel=0.1)
    assert min(h.raw["steer_cmd"] for h in hist) < -0.3  # steering did the turning


def test_tracked_point_is_the_main_gear_midpoint():
    p = plant()
    s = p.reset(Pose(0.0, 0.0, 0.0))
    cg_x, cg_y = FRAME.to_local(s.raw["lat"], s.raw["lon"])
    assert 0.2 < cg_x - s.x[0] < 0.8 and abs(cg_y - s.x[1]) < 0.01  # CG ahead of the main gear, heading east


def test_overspeed_stops_with_a_status():
    p = plant("737")
    p.reset(Pose(0.0, 0.0, 0.0))
    p.override = (1.0, 0.0, 0.0)
    status = None
    for _ in range(int(20.0 / p.dt)):
        s = p.step(np.zeros(2))
        if s.status:
            status = s.status
            break
    assert status and status.startswith("overspeed")
    assert s.raw["ground_speed"] > 60 * 0.514444


def test_lifting_a_wheel_stops_with_a_status():
    p = plant()
    p.reset(Pose(0.0, 0.0, 0.0))
    p.fdm["external_reactions/wind/magnitude"] = 3000.0  # lbf, upward: more than the weight
    for axis, value in (("x", 0), ("y", 0), ("z", -1)):
        p.fdm[f"external_reactions/wind/{axis}"] = value
    p._winds.update = lambda *a: None  # keep the lifting force set above
    for _ in range(240):
        s = p.step(np.zeros(2))
        if s.status:
            break
    assert s.status and "off the ground" in s.status


def test_non_finite_state_stops_with_a_status():
    p = plant()
    p.reset(Pose(0.0, 0.0, 0.0))
    p.fdm["external_reactions/wind/magnitude"] = float("nan")
    p._winds.update = lambda *a: None
    s = p.step(np.zeros(2))
    for _ in range(5):
        if s.status:
            break
        s = p.step(np.zeros(2))
    assert s.status and s.status.startswith("diverged")


def test_side_force_wind_pushes_sideways_with_the_documented_load():
    wind = WindSpec("side_force", speed=10.0, from_deg=180.0)  # from the south; aircraft heads east
    p = plant(wind=wind)
    s = p.reset(Pose(0.0, 0.0, 0.0))
    s = p.step(np.zeros(2))
    expected = 0.5 * RHO_SEA_LEVEL * C_SIDE * p.config.side_area * 10.0**2
    assert s.raw["wind_fy_n"] == pytest.approx(-expected, rel=0.02)  # toward the aircraft's left (north)


def test_jsbsim_wind_sets_the_air_mass_velocity():
    p = plant(wind=WindSpec("jsbsim", speed=5.0, from_deg=270.0))  # from the west, blowing east
    p.reset(Pose(0.0, 0.0, 0.0))
    assert p.fdm["atmosphere/wind-east-fps"] == pytest.approx(5.0 / 0.3048)
    assert p.fdm["atmosphere/wind-north-fps"] == pytest.approx(0.0, abs=1e-9)


def test_bad_model_name_is_an_input_error():
    ac = dataclasses.replace(load_aircraft("c172p"), jsbsim_model="no_such_plane")
    with pytest.raises(InputError, match="no_such_plane"):
        JsbsimPlant(ac, FRAME, ELEVATION)


def test_bad_jsbsim_key_is_an_input_error():
    ac = load_aircraft("c172p")
    ac = dataclasses.replace(ac, jsbsim={**ac.jsbsim, "wheelbase": 1.0})
    with pytest.raises(InputError, match="jsbsim.wheelbase"):
        JsbsimPlant(ac, FRAME, ELEVATION)


@pytest.mark.parametrize("pose", [Pose(float("nan"), 0.0, 0.0), Pose(0.0, 0.0, 0.0, speed=-1.0), Pose(1e6, 0.0, 0.0)])
def test_bad_start_pose_is_an_input_error(pose):
    with pytest.raises(InputError, match="start"):
        plant().reset(pose)


def test_two_737s_coexist_without_binding_ports(capfd):
    a, b = plant("737"), plant("737")
    sa, sb = a.reset(Pose(0.0, 0.0, 0.0)), b.reset(Pose(100.0, 0.0, 1.0))
    for _ in range(60):
        sa, sb = a.step(np.array([1.0, 0.0])), b.step(np.zeros(2))
    out, err = capfd.readouterr()
    assert "bind" not in (out + err).lower()
    assert sa.status is None and sb.status is None
    assert sa.raw["throttle"] > 0.0 and sb.raw["brake_left"] == 1.0


def test_actuator_positions_drive_it_and_none_hands_it_back_to_u():
    p = plant()
    assert isinstance(p, ActuatorPlant)
    p.reset(Pose(0.0, 0.0, 0.0))
    p.hold_actuators(Actuators(throttle=0.6, brake_left=0.2, brake_right=0.6, steering=-0.5))
    s = p.step(np.array([-100.0, 100.0]))  # u is not used while positions are held
    assert s.raw["throttle"] == pytest.approx(0.6)
    assert s.raw["brake_left"] == pytest.approx(0.4) and s.raw["brake_right"] == pytest.approx(0.4)  # the mean
    assert s.raw["steer_cmd"] == pytest.approx(-0.5)
    p.hold_actuators(None)
    s = p.step(np.zeros(2))  # the adapter again: no push at standstill holds the brakes
    assert s.raw["throttle"] == 0.0 and s.raw["brake_left"] == 1.0


def test_close_lets_go_of_jsbsim_and_reset_starts_a_new_one():
    p = plant()
    p.reset(Pose(0.0, 0.0, 0.0))
    first = p.fdm
    p.close()
    assert p.fdm is None
    s = p.reset(Pose(10.0, 0.0, 0.0))
    assert p.fdm is not None and p.fdm is not first and math.hypot(s.x[0] - 10.0, s.x[1]) < 0.5
