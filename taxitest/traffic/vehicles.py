"""Ground vehicles (tugs, service trucks): scripted obstacles that follow a path at a speed from a start time.

A vehicle's path is a polyline of waypoints [m] (from the scenario, or from an apt.dat file's service-road
network, taxitest.traffic.service_roads) with its corners rounded at turn_radius, driven as a reference
trajectory (taxitest.reference): it waits at its first waypoint until start_time, pulls away and brakes at
accel [m/s²], cruises at speed [m/s] and stands at its last waypoint afterwards. It never reacts to the
others: the aircraft give way to it. Its position is its centre; its size (length × width) bounds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taxitest.interfaces import PlantState
from taxitest.reference import build_reference
from taxitest.traffic.sizes import vehicle_radius
from taxitest.traffic.timing import RetimedReference


@dataclass(frozen=True)
class VehicleSpec:
    name: str
    waypoints: tuple[tuple[float, float], ...]  # local [m]
    speed: float  # [m/s]
    start_time: float = 0.0  # [s]
    accel: float = 1.0  # [m/s²] pulling away and braking
    turn_radius: float = 3.0  # [m] corner fillets
    length_m: float = 6.0  # a pushback tug is about 6 × 2.5 m
    width_m: float = 2.5


class GroundVehicle:
    """A vehicle on its scripted path; position/velocity_at/acceleration_at at any time t [s] (the run's clock)."""

    def __init__(self, spec: VehicleSpec):
        self.spec = spec
        self.name = spec.name
        self.radius = vehicle_radius(spec.length_m, spec.width_m)
        path = build_reference(np.asarray(spec.waypoints, dtype=float), turn_radius=spec.turn_radius,
                               speed=spec.speed, accel=spec.accel, decel=spec.accel, start_speed=0.0,
                               stop_at_end=True)
        self.path = RetimedReference(path, start_delay=spec.start_time)
        self.duration = self.path.duration  # [s] when it stands at its last waypoint for good

    def position(self, t) -> np.ndarray:
        return np.asarray(self.path.sample(t).p)

    def velocity_at(self, t) -> np.ndarray:
        return np.asarray(self.path.sample(t).velocity)

    def acceleration_at(self, t) -> np.ndarray:
        return np.asarray(self.path.sample(t).acceleration)

    def state(self, t: float) -> PlantState:
        """Its state at t as a unicycle state [p, v, θ, ω], for the logs and the others' predictions."""
        smp = self.path.sample(t)
        omega = float(smp.curvature) * float(smp.speed)
        x = np.array([*np.asarray(smp.p), *np.asarray(smp.velocity), float(smp.theta), omega])
        return PlantState(float(t), x)
