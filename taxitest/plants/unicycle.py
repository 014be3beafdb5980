"""The paper's setting: the plant is the controller's own unicycle model plus a disturbance it does not know."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.actuation import Actuation
from taxitest.dynamics import ModelParams, rk4_step, rk4_step_floats, state_from_pose
from taxitest.interfaces import PlantState, Pose
from taxitest.options import option
from taxitest.registry import PlantType

TUG_YAW_TIME_S = 0.2  # [s] time constant with which the tug brings the yaw rate to the towing law's
TUG_SIDE_GRIP = 2.0  # [1/s] rate at which the tug damps the model's sideways velocity


class UnicyclePlant:
    """Integrates taxitest.dynamics with RK4 every dt [s], holding the command and a constant force d [N].

    The command is clipped to the model's actuator limits (force_min..force_max [N],
    torque_min..torque_max [N m]); the applied values are reported in PlantState.raw. The state is kept as
    six plain floats and stepped by dynamics.rk4_step_floats (this runs at 100 Hz).
    """

    def __init__(self, params: ModelParams, *, dt: float = 0.01, disturbance=(0.0, 0.0), actuation=None):
        if not dt > 0.0:
            raise ValueError(f"plant dt must be positive, got {dt}")
        self.params = params
        self.dt = float(dt)
        self.disturbance = np.asarray(disturbance, dtype=float).reshape(2)
        self._d = (float(self.disturbance[0]), float(self.disturbance[1]))  # [N]
        self._steps = 0
        self._x: tuple[float, ...] = (0.0,) * 6
        # transport delay and rate limits on (u_F, u_τ) after the bound clip (taxitest/actuation.py)
        self._actuation = None if actuation is None else Actuation.for_plant(
            actuation, self.dt, (actuation.force_rate, actuation.torque_rate))
        self._towed = False  # started by start_tow: the log carries the tug's force and torque

    def reset(self, pose: Pose) -> PlantState:
        self._towed = False
        self._steps = 0
        self._x = tuple(state_from_pose(pose.x, pose.y, pose.theta, pose.speed).tolist())
        if self._actuation is not None:
            self._actuation.reset((0.0, 0.0))
        return self._state((0.0, 0.0))

    def step(self, u) -> PlantState:
        p = self.params
        force = min(max(float(u[0]), p.force_min), p.force_max)
        torque = min(max(float(u[1]), p.torque_min), p.torque_max)
        if self._actuation is not None:
            force, torque = self._actuation.apply((force, torque))
        dx, dy = self._d
        self._x = rk4_step_floats(self._x, force, torque, self.dt, p, dx, dy)
        self._steps += 1
        return self._state((force, torque), None if _finite(self._x) else "unicycle state is not finite")

    def begin_hold(self) -> None:
        """Nothing to restart: the command acts on the model as it is."""

    # -- the pushback tug (taxitest.plants.tug) -----------------------------------------------------
    def start_tow(self, pose: Pose) -> PlantState:
        """Reset for a towed start (the unicycle has no engines to keep at idle)."""
        self.reset(pose)
        self._towed = True
        return self._state((0.0, 0.0))

    def tow(self, cmd) -> PlantState:
        """One step pushed by the tug, through the same dynamics (the tug is not the aircraft's actuator,
        so the model's force and torque bounds do not apply): along the heading, the towing law's
        acceleration plus what cancels the model's drag there (as the JSBSim tug's feedforward cancels
        rolling resistance); across it, a force that damps sideways velocity at TUG_SIDE_GRIP (the
        towbar holds the nose where the path goes; the model's tyres have no side grip but f0); a
        torque that brings ω to the law's yaw rate in TUG_YAW_TIME_S. The disturbance keeps acting."""
        p, x = self.params, np.array(self._x)
        c, s = float(np.cos(x[4])), float(np.sin(x[4]))
        along, side = c * x[2] + s * x[3], -s * x[2] + c * x[3]
        force = p.mass * cmd.accel + p.friction * along
        lateral = -p.mass * TUG_SIDE_GRIP * side
        torque = p.yaw_inertia * (cmd.yaw_rate - float(x[5])) / TUG_YAW_TIME_S
        push = self.disturbance + lateral * np.array([-s, c])
        self._x = tuple(rk4_step(x, np.array([force, torque]), self.dt, p, push).tolist())
        self._steps += 1
        state = self._state((0.0, 0.0), None if _finite(self._x) else "unicycle state is not finite")
        state.raw.update(tug_force=float(np.hypot(force, lateral)), tug_torque=torque)
        return state

    def hold(self) -> PlantState:
        """One step at rest after the tug left (no brakes on the unicycle: the model with u = 0)."""
        return self.step(np.zeros(2))

    def close(self) -> None:
        """Nothing to let go of: the state is plain numbers."""

    def _state(self, applied: tuple[float, float], status=None) -> PlantState:
        raw = {"u_F_applied": applied[0], "u_tau_applied": applied[1], "d_x": self._d[0], "d_y": self._d[1]}
        if self._towed:
            raw.update(tug_force=0.0, tug_torque=0.0)
        return PlantState(t=self._steps * self.dt, x=np.array(self._x), raw=raw, status=status)


def _finite(x: tuple[float, ...]) -> bool:
    """Every value finite (a sum that overflows is checked value by value)."""
    return math.isfinite(sum(x)) or all(map(math.isfinite, x))


@dataclass(frozen=True)
class UnicycleOptions:
    """The [plant] keys of type = "unicycle"."""

    rate_hz: float = option(100.0, low=1.0, high=2000.0, doc="[Hz] integration rate; the plant's dt is 1 / rate_hz")


def build(parts, options: UnicycleOptions) -> UnicyclePlant:
    """The controller's own model (the run's aircraft [model]) with the scenario's constant force."""
    s = parts.scenario
    return UnicyclePlant(parts.aircraft.model, dt=1.0 / options.rate_hz, disturbance=np.array(s.disturbance.force),
                         actuation=s.actuation)


PLANT = PlantType("unicycle", UnicycleOptions, build, applies=frozenset({"force", "delay", "tow"}),
                  rate_limits=("force_rate", "torque_rate"))
