"""Actuation between the command and the plant: a transport delay and rate limits, per plant step.

A command reaches the actuators delay_s later (a whole number of plant steps: a delay line), and each
channel then moves towards it at most rate·dt per step (an actuator slew limit). With no delay and no
limits the plants do not build one, so a run without [actuation] is the same arithmetic as before.
The unicycle plant applies it to (u_F, u_τ) after its bound clip; the JSBSim plant to the adapter's
outputs (throttle, brake, nosewheel command) before they are written to JSBSim, whose own ranges
([0, 1], [0, 1], [−1, 1]) the result keeps because its inputs do.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ActuationSpec:
    """The scenario's [actuation] table. Rates are per second; inf = no limit."""

    delay_s: float = 0.0  # transport delay of every command [s]
    throttle_rate: float = math.inf  # JSBSim throttle slew [1/s]
    brake_rate: float = math.inf  # JSBSim brake slew [1/s]
    steer_rate_deg_s: float = math.inf  # JSBSim nosewheel slew [deg/s] of the steering angle
    force_rate: float = math.inf  # unicycle u_F slew [N/s]
    torque_rate: float = math.inf  # unicycle u_τ slew [N m/s]

    @property
    def is_identity(self) -> bool:
        return self.delay_s == 0.0 and all(
            math.isinf(r)
            for r in (self.throttle_rate, self.brake_rate, self.steer_rate_deg_s, self.force_rate, self.torque_rate)
        )


class Actuation:
    """A delay line of n plant steps followed by per-channel rate limits (max change per step)."""

    def __init__(self, delay_steps: int, max_steps: tuple[float, ...]):
        if delay_steps < 0:
            raise ValueError(f"delay_steps must be >= 0, got {delay_steps}")
        self.delay_steps = int(delay_steps)
        self.max_steps = tuple(float(m) for m in max_steps)
        self._line: deque = deque()
        self._out: list[float] = [0.0] * len(self.max_steps)

    @staticmethod
    def for_plant(spec: ActuationSpec, dt: float, channels: tuple[float, ...]) -> "Actuation | None":
        """The actuation for a plant of step dt [s] with per-channel rates [unit/s]; None when it is the identity."""
        if spec.delay_s == 0.0 and all(math.isinf(r) for r in channels):
            return None
        return Actuation(int(round(spec.delay_s / dt)), tuple(r * dt for r in channels))

    def reset(self, initial: tuple[float, ...]) -> None:
        """The actuators sit at initial and the delay line is full of it (nothing in flight yet)."""
        self._out = [float(v) for v in initial]
        self._line = deque([tuple(self._out)] * self.delay_steps)

    def apply(self, command: tuple[float, ...]) -> tuple[float, ...]:
        """What the actuators do this step when command is sent now."""
        if self.delay_steps:
            self._line.append(tuple(command))
            command = self._line.popleft()
        out = self._out
        for i, (target, limit) in enumerate(zip(command, self.max_steps)):
            prev = out[i]
            out[i] = min(max(target, prev - limit), prev + limit)
        return tuple(out)
