"""The paper's setting: the plant is the controller's own unicycle model plus a disturbance it does not know."""

from __future__ import annotations

import numpy as np

from taxitest.actuation import Actuation
from taxitest.aircraft import ModelParams
from taxitest.dynamics import rk4_step, state_from_pose
from taxitest.interfaces import PlantState, Pose


class UnicyclePlant:
    """Integrates taxitest.dynamics with RK4 every dt [s], holding the command and a constant force d [N].

    The command is clipped to the model's actuator limits (force_min..force_max [N],
    torque_min..torque_max [N m]); the applied values are reported in PlantState.raw.
    """

    def __init__(self, params: ModelParams, *, dt: float = 0.01, disturbance=(0.0, 0.0), actuation=None):
        if not dt > 0.0:
            raise ValueError(f"plant dt must be positive, got {dt}")
        self.params = params
        self.dt = float(dt)
        self.disturbance = np.asarray(disturbance, dtype=float).reshape(2)
        self._steps = 0
        self._x = np.zeros(6)
        # transport delay and rate limits on (u_F, u_τ) after the bound clip (taxitest/actuation.py)
        self._actuation = None if actuation is None else Actuation.for_plant(
            actuation, self.dt, (actuation.force_rate, actuation.torque_rate))

    def reset(self, pose: Pose) -> PlantState:
        self._steps = 0
        self._x = state_from_pose(pose.x, pose.y, pose.theta, pose.speed)
        if self._actuation is not None:
            self._actuation.reset((0.0, 0.0))
        return self._state(np.zeros(2))

    def step(self, u) -> PlantState:
        p = self.params
        applied = np.array([min(max(float(u[0]), p.force_min), p.force_max),
                            min(max(float(u[1]), p.torque_min), p.torque_max)])
        if self._actuation is not None:
            applied = np.array(self._actuation.apply((applied[0], applied[1])))
        self._x = rk4_step(self._x, applied, self.dt, p, self.disturbance)
        self._steps += 1
        status = None if np.isfinite(self._x).all() else "unicycle state is not finite"
        return self._state(applied, status)

    def _state(self, applied, status=None) -> PlantState:
        raw = {
            "u_F_applied": float(applied[0]),
            "u_tau_applied": float(applied[1]),
            "d_x": float(self.disturbance[0]),
            "d_y": float(self.disturbance[1]),
        }
        return PlantState(t=self._steps * self.dt, x=self._x.copy(), raw=raw, status=status)
