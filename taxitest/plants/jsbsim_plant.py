"""A JSBSim aircraft rolling on its gear, driven through the force/torque adapter.

The plant steps JSBSim at dt (1/120 s) holding u = [u_F, u_τ]. It reports the unicycle state of the
TRACKED point, the main-gear midpoint (the CG slips sideways up to ~3° in turns), in the airport's
local ENU frame: x = [p_x, p_y, v_x, v_y, θ, ω] with θ = π/2 − ψ and ω = −r.

Starting on the ground: engines are set running before run_ic (no full-thrust lurch), the aircraft
is placed so that its main-gear midpoint is at the requested pose, ground-trimmed
(simulation/do_simple_trim = 2), then held on its brakes for start_hold_s while the engine settles;
plant time starts after that. Aircraft are loaded from the project's copies (aircraft/jsbsim: the 737
without its network <input> ports, both with an external "wind" force) or, for other models, from
JSBSim's own aircraft folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taxitest.errors import InputError
from taxitest.frames import LocalFrame, heading_to_theta, theta_to_heading
from taxitest.interfaces import PlantState, Pose
from taxitest.plants.adapter import Adapter, AdapterParams, MonotoneMap
from taxitest.plants.crosswind import WindApplier, WindSpec
from taxitest.toml_input import Table

PROJECT_AIRCRAFT_ROOT = Path(__file__).resolve().parents[2] / "aircraft" / "jsbsim"
FT = 0.3048  # [m per ft]
INCH = 0.0254  # [m per in]
KT = 0.514444  # [m/s per kt]
LB_KG = 0.45359237  # [kg per lb] (weight in lbf on standard gravity = mass in lb)
MAX_GROUND_SPEED = 60 * KT  # [m/s]
MAX_START_SPEED = 30.0  # [m/s]


@dataclass(frozen=True)
class JsbsimConfig:
    """The descriptor's [jsbsim] table, checked."""

    wheelbase: float  # L [m]
    max_steer: float  # δ_max [rad]
    understeer: float  # K [s²/m]
    yaw_lag_per_speed: float  # yaw-rate time constant / speed [s²/m] (calibration result, informative)
    resistance: tuple[float, float]  # r0 [m/s²], r2 [1/m]
    thrust: MonotoneMap  # throttle -> [m/s²]
    brake: MonotoneMap  # brake cmd -> [m/s²]
    engines: int
    side_area: float  # [m²]
    front_area: float  # [m²]
    start_hold_s: float  # [s]
    gains: dict

    @staticmethod
    def from_dict(data: dict, source: str) -> "JsbsimConfig":
        t = Table(data, source, "jsbsim")
        take = t.take
        cfg = dict(
            wheelbase=take("wheelbase_m", float, low=0.1),
            max_steer=math.radians(take("max_steer_deg", float, low=0.5, high=89.0)),
            understeer=take("understeer_s2_per_m", float, 0.0, low=0.0),
            yaw_lag_per_speed=take("yaw_lag_s2_per_m", float, 0.1, low=0.0),
            resistance=(take("resistance_r0", float, 0.2, low=0.0), take("resistance_r2", float, 0.0, low=0.0)),
        )
        maps = {}
        for name, xkey, ykey in (("thrust", "thrust_throttle", "thrust_accel"), ("brake", "brake_cmd", "brake_decel")):
            xs, ys = take(xkey, list), take(ykey, list)
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs + ys):
                t.fail(ykey, "expected lists of numbers")
            try:
                maps[name] = MonotoneMap(tuple(map(float, xs)), tuple(map(float, ys)))
            except InputError as exc:
                t.fail(ykey, str(exc))
        gains = {
            key: take(key, float, default, low=0.0)
            for key, default in (("speed_gain", 1.0), ("speed_integral", 0.3), ("yaw_gain", 0.5), ("yaw_integral", 1.0))
        }
        gains["hold_brake"] = take("hold_brake", float, 1.0, low=0.0, high=1.0)
        cfg.update(
            engines=take("engines", int, 1, low=1, high=8),
            side_area=take("side_area_m2", float, 0.0, low=0.0),
            front_area=take("front_area_m2", float, 0.0, low=0.0),
            start_hold_s=take("start_hold_s", float, 6.0, low=0.0, high=60.0),
            gains=gains,
            **maps,
        )
        t.finish()
        return JsbsimConfig(**cfg)


def adapter_params(aircraft, cfg: JsbsimConfig) -> AdapterParams:
    m = aircraft.model
    return AdapterParams(
        mass=m.mass,
        yaw_inertia=m.yaw_inertia,
        friction=m.friction,
        max_yaw_rate=m.max_yaw_rate,
        thrust_accel=cfg.thrust,
        brake_decel=cfg.brake,
        resistance=cfg.resistance,
        wheelbase=cfg.wheelbase,
        max_steer=cfg.max_steer,
        understeer=cfg.understeer,
        **cfg.gains,
    )


def aircraft_root_for(model: str, aircraft_root: Path | None = None) -> Path:
    """The folder holding MODEL/MODEL.xml: the given one, else the project's copies, else JSBSim's own."""
    import jsbsim

    if aircraft_root is not None:
        return Path(aircraft_root)
    if (PROJECT_AIRCRAFT_ROOT / model / f"{model}.xml").exists():
        return PROJECT_AIRCRAFT_ROOT
    return Path(jsbsim.get_default_root_dir()) / "aircraft"


def open_fdm(model: str, dt: float, aircraft_root: Path | None = None):
    """A quiet FGFDMExec with MODEL loaded; InputError naming the model when it fails."""
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0
    root = aircraft_root_for(model, aircraft_root)
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir(), None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(root))
    try:
        ok = fdm.load_model(model)
    except Exception as exc:  # JSBSim raises on malformed XML
        raise InputError(f"JSBSim model {model!r} failed to load from {root}: {exc}") from None
    if not ok:
        raise InputError(f"JSBSim model {model!r} failed to load: no valid {root / model / (model + '.xml')}")
    fdm.set_dt(dt)
    return fdm


def _wrap(a: float) -> float:
    """An angle [rad] wrapped to [−π, π) with scalar math (wrap_angle's numpy costs ~20 µs per step)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class JsbsimPlant:
    """Plant protocol over JSBSim. raw carries actuator commands, positions and gear contact for the log."""

    def __init__(
        self,
        aircraft,
        frame: LocalFrame,
        elevation_m: float,
        *,
        wind: WindSpec = WindSpec(),
        dt: float = 1.0 / 120.0,
        aircraft_root: Path | None = None,
    ):
        if not aircraft.jsbsim_model:
            raise InputError(f"aircraft {aircraft.name!r} has no jsbsim_model; it cannot drive the JSBSim plant")
        if not (math.isfinite(elevation_m) and -500.0 <= elevation_m <= 5000.0):
            raise InputError(f"airport elevation {elevation_m!r} m is out of range; expected -500 to 5000 m MSL")
        if not (1.0 / 480.0 <= dt <= 1.0 / 60.0):
            raise InputError(f"JSBSim step {dt!r} s is out of range; expected 1/480 to 1/60 s (1/30 rocks the c172p)")
        source = str(aircraft.path) if aircraft.path else aircraft.name
        self.config = JsbsimConfig.from_dict(aircraft.jsbsim, source)
        self.aircraft = aircraft
        self.frame = frame
        self.elevation_m = elevation_m
        self.wind = wind
        self.dt = dt
        self.aircraft_root = aircraft_root
        self.adapter = Adapter(adapter_params(aircraft, self.config), dt)
        self.fdm = None
        self._fresh = open_fdm(aircraft.jsbsim_model, dt, aircraft_root)  # fails early on a bad model
        self.override = None  # (throttle, brake, steer_cmd) bypassing the adapter; for calibration
        self._gear_offset = 0.0
        self._t = 0.0
        self._accel = 0.0
        self._theta = 0.0
        self._last_speed = 0.0

    # -- set-up -----------------------------------------------------------------------------------
    def reset(self, pose: Pose) -> PlantState:
        values = (pose.x, pose.y, pose.theta, pose.speed)
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"start pose {pose} has a non-finite value")
        if not 0.0 <= pose.speed <= MAX_START_SPEED:
            raise InputError(f"start speed {pose.speed} m/s is out of range; expected 0 to {MAX_START_SPEED}")
        if math.hypot(pose.x, pose.y) > 50_000.0:
            raise InputError(f"start pose ({pose.x:.0f}, {pose.y:.0f}) m is more than 50 km from the airport")
        fresh, self._fresh = self._fresh, None
        self.fdm = fdm = fresh or open_fdm(self.aircraft.jsbsim_model, self.dt, self.aircraft_root)
        psi = float(theta_to_heading(pose.theta))
        fdm["ic/terrain-elevation-ft"] = self.elevation_m / FT
        fdm["ic/h-agl-ft"] = 3.0
        fdm["ic/psi-true-deg"] = psi
        fdm["ic/u-fps"] = pose.speed / FT
        for key in ("ic/v-fps", "ic/w-fps", "ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec", "ic/phi-deg", "ic/theta-deg"):
            fdm[key] = 0.0
        fdm["propulsion/set-running"] = -1
        self._place(pose)
        fdm.run_ic()
        self._gear_offset = self._measure_gear_offset()
        self._place(pose)
        fdm.run_ic()
        fdm["simulation/do_simple_trim"] = 2
        mass_kg = fdm["inertia/weight-lbs"] * LB_KG
        self._winds = WindApplier(self.wind, self.config.side_area, self.config.front_area, mass_kg)
        self._winds.start(fdm)
        if pose.speed == 0.0:
            self._actuate(0.0, 1.0, 0.0)
            for _ in range(int(round(self.config.start_hold_s / self.dt))):
                fdm.run()
        self._t = 0.0
        self._accel = 0.0
        self._theta = pose.theta
        state = self._state(None)
        self._last_speed = state.raw["speed"]
        self.adapter.reset(state.raw["speed"], state.x[5])
        return state

    def _place(self, pose: Pose) -> None:
        """Put the CG where the main-gear midpoint lands on pose (CG is gear_offset ahead of it)."""
        cx = pose.x + self._gear_offset * math.cos(pose.theta)
        cy = pose.y + self._gear_offset * math.sin(pose.theta)
        lat, lon = self.frame.to_geodetic(cx, cy)
        self.fdm["ic/lat-geod-deg"] = float(lat)
        self.fdm["ic/long-gc-deg"] = float(lon)

    def _measure_gear_offset(self) -> float:
        """Distance [m] the CG sits ahead of the main-gear midpoint (structural x grows aft)."""
        fdm = self.fdm
        xs = [fdm[f"gear/unit[{i}]/x-position"] for i in range(self._gear_count())]
        main_x = sorted(xs)[-2:]  # the two aft-most wheels of a tricycle
        return (sum(main_x) / 2.0 - fdm["inertia/cg-x-in"]) * INCH

    def _gear_count(self) -> int:
        count = 0
        while self.fdm.get_property_manager().hasNode(f"gear/unit[{count}]/WOW"):
            count += 1
        return count

    # -- stepping ---------------------------------------------------------------------------------
    def step(self, u: np.ndarray) -> PlantState:
        fdm = self.fdm
        speed = self._last_speed
        omega = -fdm["velocities/r-rad_sec"]
        if self.override is not None:
            throttle, brake, steer = self.override
            info = None
        else:
            info = self.adapter.step(np.asarray(u, float), speed, omega)
            throttle, brake, steer = info.throttle, info.brake, info.steer_cmd
        self._actuate(throttle, brake, steer)
        theta = float(heading_to_theta(fdm["attitude/psi-deg"]))
        v_cg = np.array([fdm["velocities/v-east-fps"], fdm["velocities/v-north-fps"]]) * FT
        self._winds.update(fdm, theta, v_cg)
        fdm.run()
        self._t += self.dt
        state = self._state(info)
        self._accel = (state.raw["speed"] - speed) / self.dt
        state.raw["accel"] = self._accel
        self._last_speed = state.raw["speed"]
        return state

    def _actuate(self, throttle: float, brake: float, steer: float) -> None:
        fdm = self.fdm
        for i in range(self.config.engines):
            fdm[f"fcs/throttle-cmd-norm[{i}]"] = throttle
            fdm[f"fcs/mixture-cmd-norm[{i}]"] = 1.0
        fdm["fcs/left-brake-cmd-norm"] = brake
        fdm["fcs/right-brake-cmd-norm"] = brake
        fdm["fcs/steer-cmd-norm"] = steer

    def _state(self, info) -> PlantState:
        fdm = self.fdm
        lat, lon = fdm["position/lat-geod-deg"], fdm["position/long-gc-deg"]
        cx, cy = self.frame.to_local(lat, lon)
        psi = fdm["attitude/psi-deg"]
        theta = self._theta + _wrap(math.pi / 2 - math.radians(psi) - self._theta)  # continuous, no 2π jumps
        self._theta = theta
        omega = -fdm["velocities/r-rad_sec"]
        ve, vn = fdm["velocities/v-east-fps"] * FT, fdm["velocities/v-north-fps"] * FT
        d = self._gear_offset
        c, s = math.cos(theta), math.sin(theta)
        # tracked point p = p_cg − d e(θ); its velocity v_cg − d ω e⊥(θ), e⊥ = (−sin θ, cos θ)
        x = np.array([cx - d * c, cy - d * s, ve + d * omega * s, vn - d * omega * c, theta, omega])
        speed = fdm["velocities/u-fps"] * FT
        raw = {
            "throttle": fdm["fcs/throttle-cmd-norm[0]"],
            "brake_left": fdm["fcs/left-brake-cmd-norm"],
            "brake_right": fdm["fcs/right-brake-cmd-norm"],
            "steer_cmd": fdm["fcs/steer-cmd-norm"],
            "steer_deg": fdm["fcs/steer-pos-deg[0]"],
            "lat": lat,
            "lon": lon,
            "psi_deg": psi,
            "speed": speed,
            "ground_speed": math.hypot(ve, vn),
            "thrust_n": sum(fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(self.config.engines)) * 4.4482216,
            "wind_fx_n": float(self._winds.force_body[0]) if self.fdm and hasattr(self, "_winds") else 0.0,
            "wind_fy_n": float(self._winds.force_body[1]) if self.fdm and hasattr(self, "_winds") else 0.0,
            "a_model": info.a_model if info else 0.0,
            "u_ref": info.u_ref if info else 0.0,
            "omega_ref": info.omega_ref if info else 0.0,
            "accel": self._accel,
        }
        for i in range(3):
            raw[f"wow_{i}"] = fdm[f"gear/unit[{i}]/WOW"]
        return PlantState(self._t, x, raw, self._health(x, raw))

    def _health(self, x: np.ndarray, raw: dict) -> str | None:
        if not all(math.isfinite(v) for v in x):
            return "diverged: non-finite state"
        for i in range(3):
            if raw[f"wow_{i}"] < 0.5:
                return f"wheel off the ground: gear unit {i} lost contact at t={self._t:.2f} s"
        if raw["ground_speed"] > MAX_GROUND_SPEED:
            return f"overspeed: {raw['ground_speed'] / KT:.1f} kt on the ground (limit 60 kt)"
        return None
