"""A JSBSim aircraft rolling on its gear, driven through the force/torque adapter.

The plant steps JSBSim at dt (1/120 s) holding u = [u_F, u_τ]. It reports the unicycle state of the
TRACKED point, the main-gear midpoint (the CG slips sideways up to ~3° in turns), in the airport's
local ENU frame: x = [p_x, p_y, v_x, v_y, θ, ω] with θ = π/2 − ψ and ω = −r.

Starting on the ground: engines are set running before run_ic (no full-thrust lurch), the aircraft
is placed so that its main-gear midpoint is at the requested pose, ground-trimmed
(simulation/do_simple_trim = 2), then held on its brakes for start_hold_s while the engine settles;
plant time starts after that. During the hold the throttle sits at start_throttle ([jsbsim], default 0):
a jet spooled up from idle gives almost no thrust for ~2 s (737: 0.08 m/s² after 2 s at full throttle),
while the reference leaves at v_ref at once, so the 737 fell 8 m behind and out of the corridor before it
moved. Holding break-away thrust against the brakes (as crews do) removes that dead time; the brakes
hold it easily (737 at 0.5: 1.0 m/s² of thrust against 6.5 m/s² of brake). Aircraft are loaded from the
project's copies (aircraft/jsbsim: the 737 without its network <input> ports, both with an external "wind"
force and a "tug" force at the nose gear) or, for other models, from JSBSim's own aircraft folder.

Pushback (taxitest.plants.tug drives these): start_tow() places the aircraft with the engines at idle;
tow() releases the brakes, keeps idle, turns the nosewheel as the towbar does and pushes at the nose
gear along it; hold() sets the brakes and the start hold's throttle once the tug has gone.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taxitest.actuation import Actuation
from taxitest.aircraft import jsbsim_model_root
from taxitest.errors import InputError
from taxitest.frames import LocalFrame, heading_to_theta, theta_to_heading, unwrap_near
from taxitest.interfaces import PlantState, Pose
from taxitest.options import option
from taxitest.plants.adapter import Adapter, AdapterParams, MonotoneMap
from taxitest.plants.crosswind import WindApplier, WindSpec
from taxitest.plants.loading import apply_loading
from taxitest.plants.surface import SurfaceApplier
from taxitest.registry import PlantType
from taxitest.toml_input import Table
from taxitest.units import FT, INCH, KT, LB, LBF

MAX_GROUND_SPEED = 60 * KT  # [m/s]
MAX_START_SPEED = 30.0  # [m/s]
TOW_MIN_STEER_SPEED = 0.3  # [m/s] speed floor of the towbar's steering law (it steers from rest)
JSBSIM_SEEDS = 2**31  # simulation/randomseed is a C int: the scenario's seed modulo this


@dataclass(frozen=True)
class JsbsimConfig:
    """The descriptor's [jsbsim] table, checked."""

    wheelbase: float  # L [m]
    max_steer: float  # δ_max [rad]
    understeer: float  # K [s²/m]
    yaw_lag_per_speed: float  # yaw-rate time constant / speed [s²/m] (calibration; the adapter's yaw lead)
    resistance: tuple[float, float]  # r0 [m/s²], r2 [1/m]
    thrust: MonotoneMap  # throttle -> [m/s²]
    brake: MonotoneMap  # brake cmd -> [m/s²]
    engines: int
    side_area: float  # [m²]
    front_area: float  # [m²]
    start_hold_s: float  # [s]
    start_throttle: float  # throttle held against the brakes during the start hold (engine pre-spool)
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
            start_throttle=take("start_throttle", float, 0.0, low=0.0, high=1.0),
            gains=gains,
            **maps,
        )
        t.finish()
        return JsbsimConfig(**cfg)


def adapter_params(aircraft, cfg: JsbsimConfig) -> AdapterParams:
    return AdapterParams(
        model=aircraft.model,
        thrust_accel=cfg.thrust,
        brake_decel=cfg.brake,
        resistance=cfg.resistance,
        wheelbase=cfg.wheelbase,
        max_steer=cfg.max_steer,
        understeer=cfg.understeer,
        yaw_lag=cfg.yaw_lag_per_speed,
        **cfg.gains,
    )


def aircraft_root_for(model: str, aircraft_root: Path | None = None) -> Path:
    """The folder holding MODEL/MODEL.xml: the given one, else the project's copies (on the search path,
    bundled: taxitest.aircraft.jsbsim_model_root), else JSBSim's own."""
    import jsbsim

    if aircraft_root is not None:
        return Path(aircraft_root)
    return jsbsim_model_root(model) or Path(jsbsim.get_default_root_dir()) / "aircraft"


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


class _Nodes:
    """Bound getters and setters of the properties read and written every step.

    fdm["name"] looks the name up on every call (a write costs ~1.1 µs, a node's setter 0.15 µs);
    these are looked up once per FGFDMExec.
    """

    def __init__(self, fdm, engines: int):
        pm = fdm.get_property_manager()

        def get(name):
            return pm.get_node(name).get_double_value

        def put(name):
            return pm.get_node(name).set_double_value

        self.r, self.psi, self.u = get("velocities/r-rad_sec"), get("attitude/psi-deg"), get("velocities/u-fps")
        self.v_east, self.v_north = get("velocities/v-east-fps"), get("velocities/v-north-fps")
        self.lat, self.lon = get("position/lat-geod-deg"), get("position/long-gc-deg")
        self.throttle = get("fcs/throttle-cmd-norm[0]")
        self.brake_left, self.brake_right = get("fcs/left-brake-cmd-norm"), get("fcs/right-brake-cmd-norm")
        self.steer_cmd, self.steer_deg = get("fcs/steer-cmd-norm"), get("fcs/steer-pos-deg[0]")
        self.thrust = tuple(get(f"propulsion/engine[{i}]/thrust-lbs") for i in range(engines))
        self.wow_0, self.wow_1, self.wow_2 = (get(f"gear/unit[{i}]/WOW") for i in range(3))
        self.set_engine = tuple((put(f"fcs/throttle-cmd-norm[{i}]"), put(f"fcs/mixture-cmd-norm[{i}]"))
                                for i in range(engines))  # (throttle, mixture) per engine
        self.set_brake_left, self.set_brake_right = put("fcs/left-brake-cmd-norm"), put("fcs/right-brake-cmd-norm")
        self.set_steer = put("fcs/steer-cmd-norm")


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
        surface=None,
        loading=None,
        actuation=None,
        seed: int = 0,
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
        self.aircraft_root = aircraft_root or jsbsim_model_root(aircraft.jsbsim_model, aircraft.path)
        self.adapter = Adapter(adapter_params(aircraft, self.config), dt)
        self.seed = int(seed) % JSBSIM_SEEDS  # JSBSim's random numbers (a model's noise, turbulence), per run
        self.fdm = None
        self._fresh = open_fdm(aircraft.jsbsim_model, dt, self.aircraft_root)  # fails early on a bad model
        self.override = None  # (throttle, brake, steer_cmd) bypassing the adapter; for calibration
        self._gear_offset = 0.0
        self._t = 0.0
        self._accel = 0.0
        self._theta = 0.0
        self._heading = 0.0  # [rad] heading_to_theta of the last state's ψ (not unwrapped): the wind load's
        self._omega = 0.0  # [rad/s] the last state's yaw rate
        self._v_cg = (0.0, 0.0)  # [m/s] the last state's CG velocity (east, north)
        self._last_speed = 0.0
        self._winds: WindApplier | None = None
        # runway surface, loading, actuator delay/rate limits (taxitest/plants/surface.py, loading.py,
        # taxitest/actuation.py); None where the scenario leaves them at their defaults
        self.loading = loading if loading is not None and not loading.is_default else None
        self._surface = SurfaceApplier(surface) if surface is not None and not surface.is_dry_default else None
        self._actuation = None
        if actuation is not None:
            limits = (actuation.throttle_rate, actuation.brake_rate,
                      actuation.steer_rate_deg_s / math.degrees(self.config.max_steer))
            self._actuation = Actuation.for_plant(actuation, dt, limits)
        self._mass_kg = 0.0
        self._towed = False  # started by start_tow: the log carries the tug's force
        self._tug_force = 0.0  # [N] the tug's force this step (0: no tug attached)

    # -- set-up -----------------------------------------------------------------------------------
    def reset(self, pose: Pose, *, start_throttle: float | None = None) -> PlantState:
        """Place the aircraft at pose and settle it on its brakes (throttle start_throttle, default the
        descriptor's, during the start hold); plant time starts after that."""
        values = (pose.x, pose.y, pose.theta, pose.speed)
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"start pose {pose} has a non-finite value")
        if not 0.0 <= pose.speed <= MAX_START_SPEED:
            raise InputError(f"start speed {pose.speed} m/s is out of range; expected 0 to {MAX_START_SPEED}")
        if math.hypot(pose.x, pose.y) > 50_000.0:
            raise InputError(f"start pose ({pose.x:.0f}, {pose.y:.0f}) m is more than 50 km from the airport")
        fresh, self._fresh = self._fresh, None
        self.fdm = fdm = fresh or open_fdm(self.aircraft.jsbsim_model, self.dt, self.aircraft_root)
        fdm["simulation/randomseed"] = self.seed
        self._nodes = _Nodes(fdm, self.config.engines)
        psi = float(theta_to_heading(pose.theta))
        fdm["ic/terrain-elevation-ft"] = self.elevation_m / FT
        fdm["ic/h-agl-ft"] = 3.0
        fdm["ic/psi-true-deg"] = psi
        fdm["ic/u-fps"] = pose.speed / FT
        zeroed = ("ic/v-fps", "ic/w-fps", "ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec", "ic/phi-deg", "ic/theta-deg")
        for key in zeroed:
            fdm[key] = 0.0
        fdm["propulsion/set-running"] = -1
        self._place(pose)
        fdm.run_ic()
        if self.loading is not None:
            apply_loading(fdm, self.loading)
            fdm.run_ic()
        self._gear_offset = self._measure_gear_offset()
        self._place(pose)
        fdm.run_ic()
        if self._surface is not None:
            self._surface.attach(fdm, self._gear_count(), pose.x, pose.y, pose.theta)
        fdm["simulation/do_simple_trim"] = 2
        mass_kg = fdm["inertia/weight-lbs"] * LB
        self._winds = WindApplier(self.wind, self.config.side_area, self.config.front_area, mass_kg)
        self._winds.start(fdm)
        if self._actuation is not None:
            held = (self.config.start_throttle, 1.0, 0.0) if pose.speed == 0.0 else (0.0, 0.0, 0.0)
            self._actuation.reset(held)
        self._mass_kg = mass_kg
        self._towed = False
        if pose.speed == 0.0:
            self._actuate(self.config.start_throttle if start_throttle is None else start_throttle, 1.0, 0.0)
            for _ in range(int(round(self.config.start_hold_s / self.dt))):
                fdm.run()
        self._t = 0.0
        self._accel = 0.0
        self._theta = pose.theta
        state = self._state(None)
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

    # -- the pushback tug (taxitest.plants.tug) -----------------------------------------------------
    def start_tow(self, pose: Pose) -> PlantState:
        """Reset for a towed start: engines at idle at the stand (no break-away thrust at the gate)."""
        self.reset(pose, start_throttle=0.0)
        self._towed = True
        return self._state(None)

    def tow(self, cmd) -> PlantState:
        """One step pushed by the tug: brakes released, engines idle, the nosewheel turned by the towbar to
        the angle whose rolling path gives the towing law's yaw rate (δ = atan(ω L / v') backwards), and
        the tug's force at the nose gear along the nosewheel: per unit mass, the law's acceleration plus
        what cancels idle thrust and rolling resistance (the descriptor's maps), as the tug driver does."""
        n, cfg = self._nodes, self.config
        backwards = max(-self._last_speed, TOW_MIN_STEER_SPEED)
        delta = math.atan(cmd.yaw_rate * cfg.wheelbase / backwards)  # right-positive, as JSBSim steers
        self._actuate(0.0, 0.0, min(max(delta / cfg.max_steer, -1.0), 1.0))
        r0, r2 = cfg.resistance
        speed = self._last_speed
        per_mass = cmd.accel - cfg.thrust(0.0) - (r0 + r2 * speed * speed)
        force = per_mass * self._mass_kg  # [N] along the nosewheel, negative: pushing tail first
        wheel = math.radians(n.steer_deg())
        self._tug_force = force
        self._set_tug(force * math.cos(wheel), force * math.sin(wheel))
        return self._advance(None)

    def hold(self) -> PlantState:
        """One step braked after the tug left, the engines at the start hold's break-away throttle."""
        self._set_tug(0.0, 0.0)
        self._tug_force = 0.0
        self._actuate(self.config.start_throttle, self.config.gains["hold_brake"], 0.0)
        return self._advance(None)

    def _set_tug(self, fx: float, fy: float) -> None:
        """The tug's force [N] in body axes (x forward, y right) at the nose gear."""
        magnitude = math.hypot(fx, fy)
        fdm = self.fdm
        fdm["external_reactions/tug/magnitude"] = magnitude / LBF
        if magnitude > 0.0:
            fdm["external_reactions/tug/x"] = fx / magnitude
            fdm["external_reactions/tug/y"] = fy / magnitude
            fdm["external_reactions/tug/z"] = 0.0

    def close(self) -> None:
        """Let go of the JSBSim instance; reset() opens a new one."""
        self.fdm = self._fresh = self._nodes = None

    def hold_actuators(self, positions) -> None:
        """taxitest.interfaces.ActuatorPlant: drive by throttle, brakes and steering (None: by u again).
        JSBSim's one brake command is the mean of the two sides; steering passes as steer_cmd (JSBSim
        steers right for a positive command, like the positions)."""
        if positions is None:
            self.override = None
        else:
            brake = 0.5 * (positions.brake_left + positions.brake_right)
            self.override = (positions.throttle, brake, positions.steering)

    # -- stepping ---------------------------------------------------------------------------------
    def begin_hold(self) -> None:
        """A new command hold starts: the adapter's speed and yaw-rate references restart from the measured state."""
        self.adapter.begin_hold()

    def step(self, u: np.ndarray) -> PlantState:
        if self._tug_force:
            self._set_tug(0.0, 0.0)
            self._tug_force = 0.0
        if self.override is not None:
            throttle, brake, steer = self.override
            adapted = None
        else:
            adapted = self.adapter.commands(u, self._last_speed, self._omega)
            throttle, brake, steer = adapted[0], adapted[1], adapted[2]
            if self._actuation is not None:
                throttle, brake, steer = self._actuation.apply((throttle, brake, steer))
        self._actuate(throttle, brake, steer)
        return self._advance(adapted)

    def _advance(self, adapted) -> PlantState:
        """Apply this step's wind load, run JSBSim one step, and report the new state. The wind load takes the
        heading and CG velocity the last state read (nothing has run JSBSim since)."""
        self._winds.update(self.fdm, self._heading, self._v_cg)
        self.fdm.run()
        self._t += self.dt
        return self._state(adapted, advanced=True)

    def _actuate(self, throttle: float, brake: float, steer: float) -> None:
        n = self._nodes
        for set_throttle, set_mixture in n.set_engine:
            set_throttle(throttle)
            set_mixture(1.0)
        n.set_brake_left(brake)
        n.set_brake_right(brake)
        n.set_steer(steer)

    def _state(self, adapted, advanced: bool = False) -> PlantState:
        """The state JSBSim holds now; adapted: the adapter's commands tuple of this step (None: no adapter);
        advanced: JSBSim ran a step since the last state (raw accel is then this step's, else the last one).

        Each property is read once. Kept for the next step: ω (the adapter's measured yaw rate), the heading
        and the CG velocity (the wind load) and the speed.
        """
        n = self._nodes
        lat, lon = n.lat(), n.lon()
        cx, cy = self.frame.to_local_point(lat, lon)
        psi = n.psi()
        heading = heading_to_theta(psi)
        self._theta = theta = unwrap_near(heading, self._theta)  # continuous, no 2π jumps
        self._heading = heading
        self._omega = omega = -n.r()
        ve, vn = n.v_east() * FT, n.v_north() * FT
        self._v_cg = (ve, vn)  # [m/s]
        d = self._gear_offset
        c, s = math.cos(theta), math.sin(theta)
        # tracked point p = p_cg − d e(θ); its velocity v_cg − d ω e⊥(θ), e⊥ = (−sin θ, cos θ)
        values = (cx - d * c, cy - d * s, ve + d * omega * s, vn - d * omega * c, theta, omega)
        fx, fy = self._winds.force_body if self._winds is not None else (0.0, 0.0)
        thrust = 0.0
        for get in n.thrust:
            thrust += get()
        wow_0, wow_1, wow_2 = n.wow_0(), n.wow_1(), n.wow_2()
        speed = n.u() * FT
        if advanced:
            self._accel = (speed - self._last_speed) / self.dt
        self._last_speed = speed
        ground_speed = math.hypot(ve, vn)
        if adapted is None:
            a_model = u_ref = omega_ref = 0.0
        else:
            a_model, u_ref, omega_ref = adapted[3], adapted[4], adapted[5]
        raw = {
            "throttle": n.throttle(),
            "brake_left": n.brake_left(),
            "brake_right": n.brake_right(),
            "steer_cmd": n.steer_cmd(),
            "steer_deg": n.steer_deg(),
            "lat": lat,
            "lon": lon,
            "psi_deg": psi,
            "speed": speed,
            "ground_speed": ground_speed,
            "thrust_n": thrust * LBF,
            "wind_fx_n": fx,
            "wind_fy_n": fy,
            "a_model": a_model,
            "u_ref": u_ref,
            "omega_ref": omega_ref,
            "accel": self._accel,
            "wow_0": wow_0,
            "wow_1": wow_1,
            "wow_2": wow_2,
        }
        if self._towed:
            raw["tug_force_n"] = self._tug_force
        status = self._health(values, (wow_0, wow_1, wow_2), ground_speed)
        if advanced and self._surface is not None:
            self._surface.update(values[0], values[1], theta)
        return PlantState(self._t, np.array(values), raw, status)

    def _health(self, x: tuple[float, ...], wow: tuple[float, ...], ground_speed: float) -> str | None:
        """Why the run must stop (None: healthy), in this order of checks."""
        if not math.isfinite(sum(x)):  # a NaN or inf anywhere makes the sum non-finite
            return "diverged: non-finite state"
        for i, contact in enumerate(wow):
            if contact < 0.5:
                return f"wheel off the ground: gear unit {i} lost contact at t={self._t:.2f} s"
        if ground_speed > MAX_GROUND_SPEED:
            return f"overspeed: {ground_speed / KT:.1f} kt on the ground (limit 60 kt)"
        return None


@dataclass(frozen=True)
class JsbsimOptions:
    """The [plant] keys of type = "jsbsim"."""

    rate_hz: float = option(120.0, low=60.0, high=480.0,
                            doc="[Hz] JSBSim's step rate; the plant's dt is 1 / rate_hz (30 Hz rocks the c172p)")


def build(parts, options: JsbsimOptions) -> JsbsimPlant:
    """The run's aircraft on its gear at the airport, under the scenario's wind (a constant disturbance force
    becomes the same acceleration on the aircraft: force / the model's mass), surface, loading and actuation."""
    from taxitest.plants.crosswind import WindSpec

    s = parts.scenario
    d = s.disturbance
    if any(d.force):
        if d.wind_model != "none":
            raise InputError(
                f"{s.where('disturbance.force')}: key disturbance.force: give either a constant force or "
                f"wind_model = {d.wind_model!r}, not both (the JSBSim plant has one external force)"
            )
        wind = WindSpec("constant_force", accel_xy=tuple(f / parts.aircraft.model.mass for f in d.force))
    else:
        wind = WindSpec(d.wind_model, speed=d.wind_speed, from_deg=d.wind_from_deg)
    surface = parts.surface_in_frame()
    try:
        return JsbsimPlant(parts.aircraft, parts.airport.frame, parts.airport.elevation_m, wind=wind,
                           dt=1.0 / options.rate_hz, surface=surface, loading=s.loading, actuation=s.actuation,
                           seed=s.seed)
    except InputError as exc:
        raise InputError(f"{s.source}: {exc}") from None


def provenance(parts) -> dict:
    """What the JSBSim plant uses beyond the scenario: the descriptor's [jsbsim] values as read (defaults filled
    in), the adapter's values built from them, and the JSBSim model file loaded with its sha256."""
    from taxitest.provenance import file_record

    aircraft = parts.aircraft
    cfg = JsbsimConfig.from_dict(dict(aircraft.jsbsim), str(aircraft.path or aircraft.name))
    adapter = dataclasses.asdict(adapter_params(aircraft, cfg))
    del adapter["model"]  # the descriptor's [model] (with the scenario's [model]) is in the resolved scenario
    config = {k: v for k, v in dataclasses.asdict(cfg).items() if k not in ("thrust", "brake", "gains")}
    model_file = aircraft_root_for(aircraft.jsbsim_model) / aircraft.jsbsim_model / f"{aircraft.jsbsim_model}.xml"
    import jsbsim

    return {"jsbsim_config": config, "adapter": adapter, "jsbsim_model": aircraft.jsbsim_model,
            "jsbsim_root": str(jsbsim.get_default_root_dir()), "model_file": file_record(model_file)}


def start_hold_s(aircraft) -> float:
    """How long the aircraft stands braked at a start [s] (the descriptor's start_hold_s)."""
    return JsbsimConfig.from_dict(dict(aircraft.jsbsim), str(aircraft.path or aircraft.name)).start_hold_s


PLANT = PlantType("jsbsim", JsbsimOptions, build, applies=frozenset({"force", "wind", "surface", "loading", "delay",
                                                                     "tow"}),
                  rate_limits=("throttle_rate", "brake_rate", "steer_rate_deg_s"), start_hold_s=start_hold_s,
                  provenance=provenance)
