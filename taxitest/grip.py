"""Measured grip of a JSBSim aircraft on a runway surface: full-brake deceleration and side grip.

Both experiments drive the actuators directly (the plant's override, as the calibration does):

  braking    accelerate to 10 m/s on a straight, then idle and full brakes: the mean deceleration from
             10 m/s to 2 m/s (speed drop / time) [m/s²], what a pilot's stopping distance sees
  side grip  full nosewheel lock with the speed ramped up slowly (speed loop on throttle): the largest
             sustained lateral acceleration u·r [m/s²] (1 s moving average); once the tyres slide the
             yaw rate stops growing with speed, so this is the turn the surface can hold
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taxitest.calibration import drive_to, experiment_plant

BRAKE_FROM = 10.0  # [m/s]
BRAKE_TO = 2.0  # [m/s]


@dataclass(frozen=True)
class Grip:
    aircraft: str
    surface: str
    brake_decel: float  # [m/s²] mean, 10 -> 2 m/s, full brakes, idle
    lateral_accel: float  # [m/s²] largest sustained u·r at full nosewheel lock


def braking_deceleration(aircraft, surface=None) -> float:
    """Mean deceleration [m/s²] from 10 to 2 m/s with idle thrust and full brakes."""
    plant = experiment_plant(aircraft, surface)
    plant.override = (0.0, 0.0, 0.0)
    for _ in range(int(0.5 / plant.dt)):
        plant.step(np.zeros(2))
    drive_to(plant, BRAKE_FROM + 0.2)
    plant.override = (0.0, 1.0, 0.0)
    t_from = t_to = None
    for k in range(int(120.0 / plant.dt)):
        v = plant.step(np.zeros(2)).raw["speed"]
        if t_from is None and v <= BRAKE_FROM:
            t_from = k * plant.dt
        if v <= BRAKE_TO:
            t_to = k * plant.dt
            break
    if t_from is None or t_to is None or t_to <= t_from:
        raise RuntimeError(f"{aircraft.name} did not brake from {BRAKE_FROM} to {BRAKE_TO} m/s within 120 s")
    return (BRAKE_FROM - BRAKE_TO) / (t_to - t_from)


def lateral_grip(aircraft, surface=None, top_speed: float = 14.0, ramp: float = 0.25) -> float:
    """Largest sustained lateral acceleration [m/s²] at full nosewheel lock, speed ramped at `ramp` m/s²."""
    plant = experiment_plant(aircraft, surface)
    plant.override = (0.0, 0.0, 1.0)
    for _ in range(int(0.5 / plant.dt)):
        plant.step(np.zeros(2))
    drive_to(plant, 2.0, steer=1.0)
    target = 2.0
    lateral = []
    while target < top_speed:
        target += ramp * plant.dt
        s = None
        v = plant._last_speed  # noqa: SLF001
        err = target - v
        plant.override = (min(max(0.2 + 1.0 * err, 0.0), 1.0), min(max(-0.5 * err, 0.0), 1.0), 1.0)
        s = plant.step(np.zeros(2))
        if s.status is not None:
            break
        lateral.append(s.raw["ground_speed"] * abs(s.x[5]))
        if v < target - 3.0:  # sliding: the aircraft no longer follows the ramp
            break
    window = int(round(1.0 / plant.dt))
    if len(lateral) < window:
        return float("nan")
    smooth = np.convolve(lateral, np.ones(window) / window, mode="valid")
    return float(np.max(smooth))


def measure(aircraft, surface_name: str, surface) -> Grip:
    return Grip(aircraft.name, surface_name, braking_deceleration(aircraft, surface), lateral_grip(aircraft, surface))
