"""Issue 15: the JSBSim plant's step was cut to the bone (values read once per step, the raw dict built in one
go, the adapter's and wind model's calls inlined) without changing a bit. PlainPlant below is the step as it
was written before (plant, adapter and wind model, the straightforward code); it runs in lockstep with the
plant on its own FGFDMExec, and every step's t, x, raw (keys, order, types, bits) and status must be the
same: a known answer on any machine, since both sides run the same JSBSim and pyproj here."""

import math
import struct

import numpy as np
import pytest

from taxitest.actuation import ActuationSpec
from taxitest.aircraft import load_aircraft
from taxitest.dynamics import acceleration
from taxitest.frames import LocalFrame, heading_to_theta, unwrap_near
from taxitest.interfaces import Actuators, PlantState, Pose
from taxitest.plants.adapter import Adapter, AdapterOutput, MonotoneMap
from taxitest.plants.crosswind import C_FRONT, C_SIDE, RHO_SEA_LEVEL, WindApplier, WindSpec
from taxitest.plants.jsbsim_plant import MAX_GROUND_SPEED, JsbsimPlant
from taxitest.plants.surface import SurfaceRegion, SurfaceSpec
from taxitest.plants.tug import TugCommand
from taxitest.units import FT, KT, LBF

pytestmark = pytest.mark.jsbsim
FRAME = LocalFrame(40.4123, -86.9368, 185.0)
ELEVATION = 185.0


def _interp(x, xs, ys):
    import bisect

    if x <= xs[0]:
        return float(ys[0])
    if x >= xs[-1]:
        return float(ys[-1])
    i = bisect.bisect_right(xs, x)
    x0, x1, y0, y1 = xs[i - 1], xs[i], ys[i - 1], ys[i]
    return float(y0 + (y1 - y0) * (x - x0) / (x1 - x0))


def _inverse(m: MonotoneMap, y):
    return _interp(y, m.ys, m.xs)


class PlainAdapter(Adapter):
    """The adapter's step as first written."""

    def step(self, u_cmd, speed, omega):
        p = self.p
        u_f, u_tau = float(u_cmd[0]), float(u_cmd[1])
        if self._new_hold:
            self._u_ref, self._w_ref = speed, omega
            self._new_hold = False
        a_model = acceleration(speed, 1.0, u_f, p.model)
        throttle, brake = self._plain_longitudinal(a_model, u_f <= 0.0, speed)
        steer = self._plain_lateral(u_tau, speed, omega)
        return AdapterOutput(throttle, brake, steer, a_model, self._u_ref, self._w_ref)

    def _plain_longitudinal(self, a_model, no_push, speed):
        p, dt = self.p, self.dt
        if speed < p.stop_speed and no_push:
            self._u_ref, self._speed_int = max(speed, 0.0), 0.0
            return 0.0, p.hold_brake
        self._u_ref = max(self._u_ref + a_model * dt, 0.0)
        error = self._u_ref - speed
        a_des = a_model + p.speed_gain * error + p.speed_integral * self._speed_int
        r0, r2 = p.resistance
        a_prop = a_des + r0 + r2 * speed * speed
        idle = _interp(0.0, p.thrust_accel.xs, p.thrust_accel.ys)
        if a_prop >= idle:
            throttle, brake = _inverse(p.thrust_accel, a_prop), 0.0
            saturated = a_prop >= p.thrust_accel.ys[-1]
        else:
            throttle, brake = 0.0, _inverse(p.brake_decel, idle - a_prop)
            saturated = idle - a_prop >= p.brake_decel.ys[-1]
        if not saturated:
            self._speed_int += error * dt
        return min(max(throttle, 0.0), 1.0), min(max(brake, 0.0), 1.0)

    def _plain_lateral(self, u_tau, speed, omega):
        p, dt = self.p, self.dt
        inertia, w_max = p.model.yaw_inertia, p.model.max_yaw_rate
        self._w_ref = min(max(self._w_ref + u_tau / inertia * dt, -w_max), w_max)
        u = max(speed, p.min_steer_speed)
        w_ff = self._w_ref + p.yaw_lag * u * u_tau / inertia
        delta_ff = math.atan(w_ff * (p.wheelbase + p.understeer * u * u) / u)
        error = self._w_ref - omega
        delta = delta_ff + p.yaw_gain * error + p.yaw_integral * self._yaw_int
        if abs(delta) < p.max_steer and speed >= p.stop_speed:
            self._yaw_int += error * dt
        delta = min(max(delta, -p.max_steer), p.max_steer)
        return -delta / p.max_steer


def side_force_body(air_body, side_area: float, front_area: float, rho=RHO_SEA_LEVEL) -> tuple[float, float]:
    """Wind load [N] in body axes (x forward, y right) for the relative air velocity air_body [m/s] (body axes)."""
    ax, ay = float(air_body[0]), float(air_body[1])
    fx = 0.5 * rho * C_FRONT * front_area * abs(ax) * ax
    fy = 0.5 * rho * C_SIDE * side_area * abs(ay) * ay
    return fx, fy


def local_to_body(vec_local, theta: float) -> tuple[float, float]:
    """A horizontal vector in the local frame -> body axes (x forward, y right) for math heading θ [rad]."""
    c, s = math.cos(theta), math.sin(theta)
    x, y = float(vec_local[0]), float(vec_local[1])
    forward = c * x + s * y
    left = -s * x + c * y
    return forward, -left


class PlainWind(WindApplier):
    """The wind model's per-step update as first written (fdm["name"] writes)."""

    def update(self, fdm, theta, v_local):
        mode = self.spec.mode
        if mode == "side_force":
            w = self._w_local
            air = local_to_body((w[0] - v_local[0], w[1] - v_local[1]), theta)
            fx, fy = side_force_body(air, self.side_area, self.front_area)
        elif mode == "constant_force":
            fx, fy = local_to_body(self._constant, theta)
        else:
            return
        self.force_body = (fx, fy)
        magnitude = float(np.hypot(fx, fy))
        fdm["external_reactions/wind/magnitude"] = magnitude / LBF
        if magnitude > 0.0:
            fdm["external_reactions/wind/x"] = fx / magnitude
            fdm["external_reactions/wind/y"] = fy / magnitude
            fdm["external_reactions/wind/z"] = 0.0


class PlainPlant(JsbsimPlant):
    """The plant's step as first written: every value read by name where it is used."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.adapter = PlainAdapter(self.adapter.p, self.dt)

    def reset(self, pose, **kw):
        state = super().reset(pose, **kw)
        self._last_speed = state.raw["speed"]
        self._winds = PlainWind(self.wind, self.config.side_area, self.config.front_area, self._mass_kg)
        return state

    def step(self, u):
        if self._tug_force:
            self._set_tug(0.0, 0.0)
            self._tug_force = 0.0
        speed = self._last_speed
        omega = -self.fdm["velocities/r-rad_sec"]
        if self.override is not None:
            throttle, brake, steer = self.override
            info = None
        else:
            info = self.adapter.step(u, speed, omega)
            throttle, brake, steer = info.throttle, info.brake, info.steer_cmd
            if self._actuation is not None:
                throttle, brake, steer = self._actuation.apply((throttle, brake, steer))
        self._actuate(throttle, brake, steer)
        return self._advance(info)

    def _advance(self, info):
        fdm = self.fdm
        speed = self._last_speed
        theta = heading_to_theta(fdm["attitude/psi-deg"])
        self._winds.update(fdm, theta, (fdm["velocities/v-east-fps"] * FT, fdm["velocities/v-north-fps"] * FT))
        fdm.run()
        self._t += self.dt
        state = self._state(info)
        if self._surface is not None:
            self._surface.update(state.x[0], state.x[1], state.x[4])
        raw = state.raw
        self._accel = raw["accel"] = (raw["speed"] - speed) / self.dt
        self._last_speed = raw["speed"]
        return state

    def _actuate(self, throttle, brake, steer):
        fdm = self.fdm
        for i in range(self.config.engines):
            fdm[f"fcs/throttle-cmd-norm[{i}]"] = throttle
            fdm[f"fcs/mixture-cmd-norm[{i}]"] = 1.0
        fdm["fcs/left-brake-cmd-norm"] = brake
        fdm["fcs/right-brake-cmd-norm"] = brake
        fdm["fcs/steer-cmd-norm"] = steer

    def _state(self, info):
        fdm = self.fdm
        lat, lon = fdm["position/lat-geod-deg"], fdm["position/long-gc-deg"]
        cx, cy = self.frame.to_local(lat, lon)
        psi = fdm["attitude/psi-deg"]
        theta = unwrap_near(heading_to_theta(psi), self._theta)
        self._theta = theta
        omega = -fdm["velocities/r-rad_sec"]
        ve, vn = fdm["velocities/v-east-fps"] * FT, fdm["velocities/v-north-fps"] * FT
        d = self._gear_offset
        c, s = math.cos(theta), math.sin(theta)
        values = (cx - d * c, cy - d * s, ve + d * omega * s, vn - d * omega * c, theta, omega)
        fx, fy = self._winds.force_body if self._winds is not None else (0.0, 0.0)
        thrust = 0.0
        for i in range(self.config.engines):
            thrust += fdm[f"propulsion/engine[{i}]/thrust-lbs"]
        wow = [fdm[f"gear/unit[{i}]/WOW"] for i in range(3)]
        raw = {
            "throttle": fdm["fcs/throttle-cmd-norm[0]"],
            "brake_left": fdm["fcs/left-brake-cmd-norm"],
            "brake_right": fdm["fcs/right-brake-cmd-norm"],
            "steer_cmd": fdm["fcs/steer-cmd-norm"],
            "steer_deg": fdm["fcs/steer-pos-deg[0]"],
            "lat": lat,
            "lon": lon,
            "psi_deg": psi,
            "speed": fdm["velocities/u-fps"] * FT,
            "ground_speed": math.hypot(ve, vn),
            "thrust_n": thrust * LBF,
            "wind_fx_n": fx,
            "wind_fy_n": fy,
            "a_model": info.a_model if info else 0.0,
            "u_ref": info.u_ref if info else 0.0,
            "omega_ref": info.omega_ref if info else 0.0,
            "accel": self._accel,
            "wow_0": wow[0],
            "wow_1": wow[1],
            "wow_2": wow[2],
        }
        if self._towed:
            raw["tug_force_n"] = self._tug_force
        return PlantState(self._t, np.array(values), raw, self._plain_health(values, wow, raw["ground_speed"]))

    def _plain_health(self, x, wow, ground_speed):
        if not math.isfinite(sum(x)):
            return "diverged: non-finite state"
        for i, contact in enumerate(wow):
            if contact < 0.5:
                return f"wheel off the ground: gear unit {i} lost contact at t={self._t:.2f} s"
        if ground_speed > MAX_GROUND_SPEED:
            return f"overspeed: {ground_speed / KT:.1f} kt on the ground (limit 60 kt)"
        return None


def _bits(v):
    return type(v).__name__, struct.pack("<d", v)


def same(a: PlantState, b: PlantState, where: str) -> None:
    assert _bits(a.t) == _bits(b.t), where
    assert type(a.x) is np.ndarray and a.x.dtype == b.x.dtype and a.x.shape == b.x.shape, where
    assert a.x.tobytes() == b.x.tobytes(), f"{where}: x {a.x} != {b.x}"
    assert list(a.raw) == list(b.raw), where
    for key in b.raw:
        assert _bits(a.raw[key]) == _bits(b.raw[key]), f"{where}: raw[{key!r}] {a.raw[key]!r} != {b.raw[key]!r}"
    assert a.status == b.status, where


def pair(name="c172p", **kw):
    return (JsbsimPlant(load_aircraft(name), FRAME, ELEVATION, **kw),
            PlainPlant(load_aircraft(name), FRAME, ELEVATION, **kw))


def commands(k):
    """A 10 Hz command that speeds up, turns left (from θ = 1.4 rad past north, where ψ wraps), brakes, stops."""
    if k < 240:
        return np.array([1.5, 0.0])
    if k < 900:
        return np.array([0.3, 0.4 if (k // 120) % 2 == 0 else 0.1])
    if k < 1100:
        return np.array([-2.0, -0.3])
    return np.array([-0.5, 0.0])


def lockstep(plants, steps, pose=Pose(0.0, 0.0, 1.4), each=None):
    states = [p.reset(pose) for p in plants]
    same(*states, "reset")
    for k in range(steps):
        u = commands(k)
        for p in plants:
            if k % 12 == 0:
                p.begin_hold()
            if each is not None:
                each(p, k)
        states = [p.step(u) for p in plants]
        same(*states, f"step {k}")
    return states


@pytest.mark.parametrize("wind", [WindSpec(), WindSpec("constant_force", accel_xy=(-1.5, 0.0)),
                                  WindSpec("side_force", speed=8.0, from_deg=250.0),
                                  WindSpec("jsbsim", speed=3.0, from_deg=10.0)], ids=lambda w: w.mode)
def test_every_step_is_the_plain_steps_bit_for_bit_in_each_wind_mode(wind):
    fast, plain = pair(wind=wind)
    end = lockstep((fast, plain), 1300)
    assert end[0].x[4] > math.pi / 2  # it turned past north (ψ wrapped, θ kept continuous)


def test_the_same_with_actuator_limits_a_surface_patch_and_actuator_overrides():
    patch = SurfaceRegion("ice", 0.1, center=(-15.0, 0.0), radius=6.0)
    kw = dict(actuation=ActuationSpec(delay_s=0.05, throttle_rate=0.5, steer_rate_deg_s=20.0),
              surface=SurfaceSpec(condition="wet", regions=(patch,)))

    def override(p, k):
        if k == 400:
            p.hold_actuators(Actuators(throttle=0.2, brake_left=0.1, brake_right=0.3, steering=-0.4))
        elif k == 520:
            p.hold_actuators(None)

    lockstep(pair(**kw), 700, each=override)


def test_the_same_with_two_engines_and_a_lifted_wheel():
    fast, plain = pair("737")

    def lift(p, k):
        if k == 300:
            p.fdm["external_reactions/wind/magnitude"] = 400000.0  # lbf upwards, more than the weight
            p.fdm["external_reactions/wind/z"] = -1.0

    end = lockstep((fast, plain), 400, each=lift)
    assert end[0].status is not None and end[0].status.startswith("wheel off the ground")


def test_the_same_when_towed_then_held_then_driven():
    plants = pair()
    states = [p.start_tow(Pose(0.0, 0.0, 1.0)) for p in plants]
    same(*states, "start_tow")
    for k in range(400):
        if k < 300:
            cmd = TugCommand(accel=-0.3 if k < 150 else 0.1, yaw_rate=0.05 if k < 200 else -0.05, reverse_speed=1.0)
            states = [p.tow(cmd) for p in plants]
        else:
            states = [p.hold() for p in plants]
        same(*states, f"towed step {k}")
    for k in range(240):
        for p in plants:
            if k % 12 == 0:
                p.begin_hold()
        states = [p.step(np.array([0.8, 0.1])) for p in plants]
        same(*states, f"driven step {k}")
