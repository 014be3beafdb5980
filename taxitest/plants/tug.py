"""The pushback tug: a towing law that tracks the pushback path, and the plant wrapper that applies it.

The tug moves the aircraft tail first. In reverse the tracked point (main-gear midpoint) still moves
along ±e(θ), so the law works on the reversed vehicle: motion heading θ' = θ + π, speed v' = −u ≥ 0
(u: speed along the nose). Against the path's point p_ref(t) (motion direction φ, curvature κ, speed
v_ref, acceleration a_ref) with along-track error e_s and cross-track error e_d (left of the motion):

    v'_cmd = clip(v_ref − k_s e_s, 0, SPEED_LIMIT)               the tug's speed limit
    a'     = clip(a_ref + k_v (v'_cmd − v') + k_i ∫(v'_cmd − v') dt, ±MAX_ACCEL)
    ω_cmd  = v' κ − k_θ wrap(θ' − φ) − k_d v' e_d                 a kinematic path follower

linearised, ė_d = v' e_θ and ė_θ = −k_θ e_θ − k_d v'² e_d: with k_θ = 0.6 1/s, k_d = 0.09 1/m² the
heading/cross-track pair is critically damped at v' = 1 m/s (ω_n 0.3 rad/s). The plant turns
(a', ω_cmd) into what a tug does to it: taxitest.plants.jsbsim_plant pushes at the nose gear along
the nosewheel, which the towbar turns to the angle whose rolling path gives ω_cmd; the unicycle plant
applies the same as force and torque through its own dynamics.

TowedPlant is the Plant the runner drives when a route starts with a pushback: it tows the plant until
t_tow, holds it braked until t_taxi and then passes the controller's commands through; raw["phase"]
says which (taxitest.pushback explains the timeline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.interfaces import PlantState, Pose

SPEED_LIMIT = 1.0  # [m/s] the tug never pushes faster
MAX_ACCEL = 1.0  # [m/s²] largest push or pull per unit mass the tug applies beyond resistance


@dataclass(frozen=True)
class TugCommand:
    """What the towing law asks of the plant this step."""

    accel: float  # [m/s²] along the nose (negative: pushing backwards), beyond the plant's own resistance
    yaw_rate: float  # ω_cmd [rad/s], counter-clockwise positive
    reverse_speed: float  # v'_cmd [m/s], the backward speed the law aims for


@dataclass
class TowingLaw:
    """Tracks a pushback path (a Reference in the direction of motion) with the tracked point."""

    k_s: float = 0.5  # [1/s] along-track error -> speed
    k_v: float = 1.0  # [1/s] speed error -> acceleration
    k_i: float = 0.3  # [1/s²] integral of the speed error (rolling resistance, idle thrust not in the feedforward)
    k_theta: float = 0.6  # [1/s]
    k_d: float = 0.09  # [1/m²]
    speed_limit: float = SPEED_LIMIT
    max_accel: float = MAX_ACCEL

    def __post_init__(self):
        self._integral = 0.0

    def reset(self) -> None:
        self._integral = 0.0

    def command(self, t: float, x: np.ndarray, path, dt: float) -> TugCommand:
        """The tug's command at time t [s] for the plant state x (the unicycle state of the tracked point)."""
        ref = path.sample(t)
        phi = float(ref.theta)
        c, s = math.cos(phi), math.sin(phi)
        ex, ey = float(x[0] - ref.p[0]), float(x[1] - ref.p[1])
        e_s, e_d = c * ex + s * ey, -s * ex + c * ey
        theta = float(x[4])
        v_rev = -(math.cos(theta) * float(x[2]) + math.sin(theta) * float(x[3]))
        v_cmd = min(max(float(ref.speed) - self.k_s * e_s, 0.0), self.speed_limit)
        along = float(ref.acceleration[0]) * c + float(ref.acceleration[1]) * s
        error = v_cmd - v_rev
        a_rev = along + self.k_v * error + self.k_i * self._integral
        if abs(a_rev) < self.max_accel:
            self._integral += error * dt
        a_rev = min(max(a_rev, -self.max_accel), self.max_accel)
        e_theta = math.remainder(theta + math.pi - phi, 2 * math.pi)
        v_eff = max(v_rev, 0.0)
        omega = v_eff * float(ref.curvature) - self.k_theta * e_theta - self.k_d * v_eff * e_d
        return TugCommand(-a_rev, omega, v_cmd)


class TowedPlant:
    """Plant protocol over a plant that offers start_tow(pose), tow(TugCommand) and hold(): towed along
    pushback.path until t_tow, braked until t_taxi, then driven by the controller's u."""

    def __init__(self, plant, pushback, law: TowingLaw | None = None):
        self.plant = plant
        self.pushback = pushback
        self.law = law or TowingLaw()
        self.dt = plant.dt
        self._state: PlantState | None = None

    def reset(self, pose: Pose) -> PlantState:
        self.law.reset()
        return self._mark(self.plant.start_tow(pose))

    def step(self, u) -> PlantState:
        t, x = self._state.t, self._state.x
        phase = self.pushback.phase(t)
        if phase == "pushback":
            state = self.plant.tow(self.law.command(t, x, self.pushback.path, self.dt))
        elif phase == "hold":
            state = self.plant.hold()
        else:
            state = self.plant.step(u)
        return self._mark(state)

    def _mark(self, state: PlantState) -> PlantState:
        state.raw["phase"] = self.pushback.phase(state.t)
        self._state = state
        return state

    def begin_hold(self) -> None:
        self.plant.begin_hold()

    def close(self) -> None:
        self.plant.close()
