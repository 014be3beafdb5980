"""Calibration of a JSBSim aircraft: experiments on the real plant, fits, and the descriptor text.

Experiments (actuators driven directly, bypassing the adapter):
  static thrust  brakes held, throttle stepped 0 → 1: thrust / mass → map A_T(thr) [m/s²]; spool time
  coast-down     accelerate, throttle idle: resistance r(u) = T/m − a = r0 + r2 u²  [m/s²]
  brake steps    from speed, throttle idle, brake b: A_B(b) = −a − r(u) + T/m [m/s²]
  steering       steady turns at several speeds and steer commands: r = u tanδ / (L + K u²) → K [s²/m];
                 steer steps: 63 % time of the yaw rate τ = c u → c [s²/m]
The fitted numbers fill the descriptor's [jsbsim] table and the unicycle [model] (unit mass):
  f0 = GRIP_SHARE 0.8 A_B(1) / V_TAXI (tyre side grip, below); force_max = 0.8 (A_T(1) − r(V_TAXI)) + f0 V_TAXI;
  force_min = f0 V_TAXI − 0.8 A_B(1); max_yaw_rate = V_TAXI tanδ_max / (L + K V_TAXI²);
  torque bound = max_yaw_rate / (c V_TAXI).

Why f0 is not the drag: the unicycle's friction is isotropic, v̇ = −(f0/m) v + (u_F/m) e(θ), so it is
also the only thing that turns the velocity towards the heading. With the coast-down drag (0.05 1/s)
the model slides sideways like on ice (a 20 s time constant), and the MPC learnt to yaw the nose to
push the velocity sideways, which a tyre-borne aircraft cannot do: on the c172p the plan yawed the
aircraft 1.3 rad off the path and the corridor CBF went infeasible. On tyres the velocity follows the
heading within a fraction of a second, so f0 should be large; the bound is braking: the adapter
realises the model's longitudinal acceleration a = u_F − f0 u (any f0), so at the taxi speed the model
brakes with u_F − f0 V_TAXI and at standstill it needs u_F < 0 to stop. Both force bounds are the
measured ones shifted by f0 V_TAXI (exact at V_TAXI; below it the model accelerates harder and brakes
less than the aircraft, above it the reverse), and f0 takes GRIP_SHARE of the braking budget so that
force_min = −(1 − GRIP_SHARE) 0.8 A_B(1) < 0. The coast-down drag stays in the adapter (r0 + r2 u²).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import Pose
from taxitest.units import LB

V_TAXI = 3.0  # reference taxi speed for the bounds [m/s]
GRIP_SHARE = 0.75  # share of the model's braking budget at V_TAXI spent on f0 V_TAXI (module docstring)
THROTTLES = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0)
BRAKES = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
STEER_SPEEDS = (2.0, 3.0, 5.0)
STEER_CMDS = (0.25, 0.5, 0.75, 1.0)
DRIVE_MAX_S = 90.0  # [s] the longest drive_to may take


@dataclass
class Calibration:
    """Measured data and fitted numbers for one aircraft."""

    name: str
    mass_kg: float
    izz_kgm2: float
    wheelbase: float
    max_steer_deg: float
    throttle: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thrust_accel: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spool_s: float = 0.0
    coast_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coast_resistance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    resistance: tuple[float, float] = (0.0, 0.0)
    brake_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    brake_decel: np.ndarray = field(default_factory=lambda: np.zeros(0))
    turns: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # rows u [m/s], δ [rad], |r| [rad/s]
    understeer: float = 0.0
    yaw_steps: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # rows u [m/s], τ [s]
    yaw_lag: float = 0.0
    model: dict = field(default_factory=dict)


def experiment_plant(aircraft, surface=None):
    """A JSBSim plant for the experiments here and in taxitest.grip: on its brakes at an empty field, from idle."""
    from taxitest.plants.jsbsim_plant import JsbsimPlant

    plant = JsbsimPlant(aircraft, LocalFrame(0.0, 0.0), 0.0, surface=surface)
    plant.config = dataclasses.replace(plant.config, start_throttle=0.0)  # experiments start from idle
    plant.reset(Pose(0.0, 0.0, math.pi / 2))
    return plant


def _run(plant, seconds: float, throttle: float, brake: float):
    plant.override = (throttle, brake, 0.0)
    out = []
    for _ in range(int(round(seconds / plant.dt))):
        out.append(plant.step(np.zeros(2)))
    return out


def drive_to(plant, speed: float, steer: float = 0.0) -> None:
    """Full-ish throttle then a P loop, steering held at steer_cmd, until the body speed reaches speed [m/s];
    RuntimeError when 90 s are not enough."""
    for _ in range(int(DRIVE_MAX_S / plant.dt)):
        v = plant._last_speed  # noqa: SLF001 - the plant's measured body speed
        if v >= speed:
            return
        plant.override = (min(1.0, 0.3 + 0.3 * (speed - v)), 0.0, steer)
        plant.step(np.zeros(2))
    raise RuntimeError(f"{plant.aircraft.name} did not reach {speed} m/s in {DRIVE_MAX_S:g} s")


def measure_thrust(aircraft, cal: Calibration, surface=None) -> None:
    plant = experiment_plant(aircraft, surface)
    accel = []
    for thr in THROTTLES:
        states = _run(plant, 8.0, thr, 1.0)
        accel.append(np.mean([s.raw["thrust_n"] for s in states[-120:]]) / cal.mass_kg)
    plant = experiment_plant(aircraft, surface)
    thrust = np.array([s.raw["thrust_n"] for s in _run(plant, 8.0, 0.3, 1.0)])
    start, end = thrust[0], thrust[-1]
    reached = np.nonzero(thrust - start >= 0.632 * (end - start))[0]
    cal.spool_s = float(reached[0] * plant.dt) if reached.size else float("nan")
    cal.throttle = np.array(THROTTLES)
    cal.thrust_accel = np.maximum.accumulate(np.array(accel))


def measure_coast(aircraft, cal: Calibration, top: float, surface=None) -> None:
    """Resistance T/m − a from speed holds at 1..top m/s and an idle coast-down from top."""
    plant = experiment_plant(aircraft, surface)
    _run(plant, 0.5, 0.0, 0.0)
    samples = []
    for target in (1.0, 2.0, 4.0, 6.0, top):
        drive_to(plant, target)
        held = []
        for _ in range(int(6.0 / plant.dt)):
            err = target - plant._last_speed
            plant.override = (min(max(0.1 + 1.0 * err, 0.0), 1.0), 0.0, 0.0)
            held.append(plant.step(np.zeros(2)))
        samples.append(held[-360:])
    samples.append(_run(plant, 30.0, 0.0, 0.0))
    us, rs = [], []
    win = 60  # 0.5 s moving average against gear chatter
    kernel = np.ones(win) / win
    for states in samples:
        u = np.array([s.raw["speed"] for s in states])
        brake = np.array([s.raw["brake_left"] for s in states])
        thrust = np.array([s.raw["thrust_n"] for s in states]) / cal.mass_kg
        r = np.convolve(thrust - np.gradient(u, plant.dt), kernel, mode="same")
        keep = (u > 0.5) & (brake == 0.0)
        keep[:win] = keep[-win:] = False
        us.append(u[keep][::10])
        rs.append(r[keep][::10])
    us, r = np.concatenate(us), np.concatenate(rs)
    design = np.column_stack([np.ones_like(us), us**2])
    coef, *_ = np.linalg.lstsq(design, r, rcond=None)
    cal.coast_speed, cal.coast_resistance = us, r
    cal.resistance = (max(float(coef[0]), 0.0), max(float(coef[1]), 0.0))


def _resistance(cal: Calibration, u):
    return cal.resistance[0] + cal.resistance[1] * np.asarray(u) ** 2


def measure_brakes(aircraft, cal: Calibration, start: float, surface=None) -> None:
    decel = []
    for b in BRAKES:
        plant = experiment_plant(aircraft, surface)
        _run(plant, 0.5, 0.0, 0.0)
        drive_to(plant, start)
        states = _run(plant, 1.0, 0.0, b)[30:]  # skip the first 0.25 s (brake onset)
        u = np.array([s.raw["speed"] for s in states])
        keep = u > 1.0
        if keep.sum() < 10:
            keep[:10] = True
        thrust = np.array([s.raw["thrust_n"] for s in states]) / cal.mass_kg
        a = np.polyfit(np.arange(keep.sum()) * plant.dt, u[keep], 1)[0]
        decel.append(float(-a - np.mean(_resistance(cal, u[keep])) + np.mean(thrust[keep])))
    cal.brake_cmd = np.array((0.0,) + BRAKES)
    cal.brake_decel = np.maximum.accumulate(np.maximum(np.array([0.0] + decel), 0.0))


def measure_steering(aircraft, cal: Calibration, surface=None) -> None:
    turns, steps = [], []
    for speed in STEER_SPEEDS:
        for cmd in STEER_CMDS:
            plant = experiment_plant(aircraft, surface)
            _run(plant, 0.5, 0.0, 0.0)
            drive_to(plant, speed)
            r_hist, u_hist = [], []
            for _ in range(int(8.0 / plant.dt)):
                v = plant._last_speed
                err = speed - v
                thr = min(max(0.25 + 0.5 * err, 0.0), 1.0)
                plant.override = (thr, min(max(-0.3 * err, 0.0), 1.0), cmd)
                s = plant.step(np.zeros(2))
                r_hist.append(abs(s.x[5]))
                u_hist.append(s.raw["speed"])
            r_hist, u_hist = np.array(r_hist), np.array(u_hist)
            delta = math.radians(abs(s.raw["steer_deg"]))
            tail = slice(-240, None)
            turns.append((float(np.mean(u_hist[tail])), delta, float(np.mean(r_hist[tail]))))
            if cmd == 0.5:
                final = np.mean(r_hist[tail])
                reached = np.nonzero(r_hist >= 0.632 * final)[0]
                steps.append((speed, float(reached[0] * plant.dt) if reached.size else float("nan")))
    cal.turns = np.array(turns)
    u, d, r = cal.turns.T
    grid = np.linspace(0.0, 0.05, 2001)  # K [s²/m]: least squares on the yaw rate itself
    cost = [np.sum((r - u * np.tan(d) / (cal.wheelbase + k * u**2)) ** 2) for k in grid]
    cal.understeer = float(grid[int(np.argmin(cost))])
    cal.yaw_steps = np.array(steps)
    su, tau = cal.yaw_steps.T
    cal.yaw_lag = float(np.sum(tau * su) / np.sum(su**2))


def fit_model(cal: Calibration) -> dict:
    brake = 0.8 * float(cal.brake_decel[-1])
    f0 = GRIP_SHARE * brake / V_TAXI
    w_max = V_TAXI * math.tan(math.radians(cal.max_steer_deg)) / (cal.wheelbase + cal.understeer * V_TAXI**2)
    tau = max(cal.yaw_lag * V_TAXI, 0.05)
    cal.model = {
        "mass": 1.0,
        "yaw_inertia": 1.0,
        "friction": round(f0, 4),
        "force_min": round(f0 * V_TAXI - brake, 3),
        "force_max": round(0.8 * (float(cal.thrust_accel[-1]) - float(_resistance(cal, V_TAXI))) + f0 * V_TAXI, 3),
        "torque_min": round(-w_max / tau, 3),
        "torque_max": round(w_max / tau, 3),
        "max_yaw_rate": round(w_max, 4),
        "max_speed": 10.0,
    }
    return cal.model


def calibrate(aircraft, surface=None) -> Calibration:
    """Run all experiments on aircraft (its [jsbsim] wheelbase, steering limit, engines are used) and fit.
    surface: a taxitest.plants.surface.SurfaceSpec for every experiment (None: JSBSim's dry runway)."""
    from taxitest.plants.jsbsim_plant import JsbsimConfig

    cfg = JsbsimConfig.from_dict(aircraft.jsbsim, str(aircraft.path))
    plant = experiment_plant(aircraft, surface)
    cal = Calibration(
        name=aircraft.name,
        mass_kg=plant.fdm["inertia/weight-lbs"] * LB,
        izz_kgm2=plant.fdm["inertia/izz-slugs_ft2"] * 14.5939029 * 0.09290304,
        wheelbase=cfg.wheelbase,
        max_steer_deg=math.degrees(cfg.max_steer),
    )
    measure_thrust(aircraft, cal, surface)
    measure_coast(aircraft, cal, top=8.0, surface=surface)
    measure_brakes(aircraft, cal, start=9.0, surface=surface)
    measure_steering(aircraft, cal, surface)
    fit_model(cal)
    return cal


def _fmt_list(values) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def descriptor_text(existing: str, cal: Calibration, cfg) -> str:
    """The descriptor with [model] and [jsbsim] regenerated; everything before [model] kept verbatim."""
    head = existing.split("\n[model]", 1)[0].rstrip() + "\n"
    m = cal.model
    gains = cfg.gains
    return head + f"""
[model]
# Generated by `taxitest calibrate {cal.name} --write`. The controller's unicycle with unit mass:
# u_F is a commanded acceleration [m/s^2], u_tau a commanded yaw acceleration [rad/s^2].
# friction f0 [1/s]: tyre side grip, {GRIP_SHARE:g} x 0.8 x full-brake decel / {V_TAXI:g} m/s (not the drag; calibration.py);
# force bounds: 0.8 x (full-thrust accel - resistance at {V_TAXI:g} m/s) and -0.8 x full-brake decel, both + f0 x {V_TAXI:g} m/s;
# max_yaw_rate: full nosewheel at {V_TAXI:g} m/s with understeer; torque bound: that rate / yaw time constant.
mass = {m['mass']}
yaw_inertia = {m['yaw_inertia']}
friction = {m['friction']}
force_min = {m['force_min']}
force_max = {m['force_max']}
torque_min = {m['torque_min']}
torque_max = {m['torque_max']}
max_yaw_rate = {m['max_yaw_rate']}
max_speed = {m['max_speed']}

[jsbsim]
# Plant side, read by taxitest/plants/jsbsim_plant.py. Measured on JSBSim: mass {cal.mass_kg:.0f} kg,
# Izz {cal.izz_kgm2:.3g} kg m^2, engine spool to 63 % (idle -> 0.3) {cal.spool_s:.2f} s.
wheelbase_m = {cal.wheelbase}
max_steer_deg = {cal.max_steer_deg:.4g}
understeer_s2_per_m = {cal.understeer:.5f}   # r = u tan(delta) / (L + K u^2)
yaw_lag_s2_per_m = {cal.yaw_lag:.4f}      # yaw-rate 63 % time = this x speed
resistance_r0 = {cal.resistance[0]:.4f}          # [m/s^2] resistance r(u) = r0 + r2 u^2 (coast-down)
resistance_r2 = {cal.resistance[1]:.6f}          # [1/m]
thrust_throttle = {_fmt_list(cal.throttle)}
thrust_accel = {_fmt_list(_strict(cal.thrust_accel))}   # static thrust / mass [m/s^2]
brake_cmd = {_fmt_list(cal.brake_cmd)}
brake_decel = {_fmt_list(_strict(cal.brake_decel))}   # braking deceleration [m/s^2]
engines = {cfg.engines}
side_area_m2 = {cfg.side_area}
front_area_m2 = {cfg.front_area}
start_hold_s = {cfg.start_hold_s}
start_throttle = {cfg.start_throttle}
speed_gain = {gains['speed_gain']}
speed_integral = {gains['speed_integral']}
yaw_gain = {gains['yaw_gain']}
yaw_integral = {gains['yaw_integral']}
hold_brake = {gains['hold_brake']}
"""  # noqa: E501 (the generated descriptor's comment lines, as the committed aircraft files have them)


def _strict(values: np.ndarray) -> np.ndarray:
    """Make a measured map strictly increasing (ties nudged by 1e-3) so it stays invertible."""
    out = np.array(values, float)
    for i in range(1, out.size):
        out[i] = max(out[i], out[i - 1] + 1e-3)
    return out


def plot(cal: Calibration, path) -> None:
    """Fit against measurement, four panels, one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(10, 8))
    a = ax[0, 0]
    a.plot(cal.throttle, cal.thrust_accel, "o", label="measured (brakes held)")
    xs = np.linspace(0, 1, 101)
    a.plot(xs, np.interp(xs, cal.throttle, cal.thrust_accel), "-", label="map A_T")
    a.set(xlabel="throttle", ylabel="thrust / mass [m/s²]", title=f"{cal.name}: thrust map (spool {cal.spool_s:.2f} s)")
    a.legend()
    a = ax[0, 1]
    a.plot(cal.coast_speed, cal.coast_resistance, ".", ms=3, label="coast-down T/m − a")
    us = np.linspace(0, max(cal.coast_speed.max(initial=1.0), 1.0), 50)
    a.plot(us, _resistance(cal, us), "-", label=f"r0 + r2 u² ({cal.resistance[0]:.3f}, {cal.resistance[1]:.2g})")
    a.set(xlabel="speed [m/s]", ylabel="resistance [m/s²]", title="coast-down")
    a.legend()
    a = ax[1, 0]
    a.plot(cal.brake_cmd, cal.brake_decel, "o-", label="measured from 9 m/s")
    a.set(xlabel="brake command", ylabel="deceleration [m/s²]", title="brake map A_B")
    a.legend()
    a = ax[1, 1]
    u, d, r = cal.turns.T
    kin = u * np.tan(d) / cal.wheelbase
    fit = u * np.tan(d) / (cal.wheelbase + cal.understeer * u**2)
    a.plot(kin, r, "o", label="measured vs kinematic u tanδ/L")
    a.plot(fit, r, "x", label=f"measured vs understeer fit (K = {cal.understeer:.4f})")
    lim = max(kin.max(), r.max()) * 1.05
    a.plot([0, lim], [0, lim], "k:", lw=1)
    a.set(xlabel="predicted yaw rate [rad/s]", ylabel="measured yaw rate [rad/s]", title="steady turns (2, 3, 5 m/s)")
    a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
