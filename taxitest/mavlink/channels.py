"""Channel maps: HIL_ACTUATOR_CONTROLS and MANUAL_CONTROL <-> the plant command u = [u_F, u_τ].

Mode "force_torque" (default; what the project's own controllers speak):
    controls[0] = u_F / S_F,  controls[1] = u_τ / S_τ,  others unused,
    with S_F = max(|force_min|, |force_max|) [N] and S_τ = max(|torque_min|, |torque_max|) [N m]
    of the aircraft's [model]; the result is clipped to the model bounds.
Mode "actuators" (what an autopilot's mixer would output):
    controls[0] throttle 0..1, controls[1] left brake 0..1, controls[2] right brake 0..1,
    controls[3] steering −1..1 (positive = nose right, i.e. a right turn).
    throttle -> u_F = throttle · force_max; brakes -> a retarding force of up to |force_min| that
    stops the aircraft but never reverses it, and yaw damping; steering -> u_τ = −steering · S_τ
    (θ is counter-clockwise, so a right turn is negative torque); differential braking adds
    u_τ = (left − right) · S_τ / 2.
MANUAL_CONTROL (a ground-station joystick, axes −1000..1000): x > 0 throttle, x < 0 brakes on
both sides, r steering (positive right); mapped through the "actuators" rules.
HIL_ACTUATOR_CONTROLS with the armed bit (mode & 128) clear means idle thrust and full brakes.

Valid values: the channels a mode uses must be finite and inside the ranges above (force_torque:
both −1..1, the MAVLink range), within CHANNEL_TOLERANCE; MANUAL_CONTROL x and r within −1000..1000
(r = INT16_MAX, "no such axis" in MAVLink, means steering centred). `check` and `check_manual` name
the first value that is not; the server then holds the failsafe (it never clips or zeroes such a
value into a command). Unused channels are not looked at (PX4 sends NaN on unused outputs).

Every decoded message is a Command: u for plants that take force and torque, plus the actuator
positions themselves when the message (or the failsafe) gave positions. A plant that takes actuator
positions (taxitest.interfaces.ActuatorPlant: the JSBSim plant) is driven by them directly, bypassing
its force/torque adapter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.dynamics import ModelParams
from taxitest.interfaces import Actuators

MODES = ("force_torque", "actuators")
MODE_FLAG_ARMED = 128
FLAG_LOCKSTEP = 1
CHANNEL_TOLERANCE = 1e-6  # float32 rounding allowed beyond a channel's range
CHANNEL_RANGES = {  # per mode: (name, low, high) of each channel used, in channel order
    "force_torque": (("u_F", -1.0, 1.0), ("u_tau", -1.0, 1.0)),
    "actuators": (("throttle", 0.0, 1.0), ("brake_left", 0.0, 1.0), ("brake_right", 0.0, 1.0),
                  ("steering", -1.0, 1.0)),
}
MANUAL_AXIS_MAX = 1000
MANUAL_AXIS_ABSENT = 32767  # INT16_MAX: the axis does not exist


IDLE_FULL_BRAKES = Actuators(0.0, 1.0, 1.0, 0.0)


@dataclass(frozen=True)
class Command:
    """One decoded command: u = [u_F, u_τ] for force/torque plants; actuators when positions were given."""

    u: np.ndarray
    actuators: Actuators | None = None


@dataclass(frozen=True)
class ChannelMap:
    """Converts between MAVLink control channels and commands; dt is the plant step [s] (for no-reverse braking)."""

    model: ModelParams
    dt: float
    mode: str = "force_torque"

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"channel mode {self.mode!r}: expected one of {', '.join(MODES)}")

    @property
    def force_scale(self) -> float:
        return max(abs(self.model.force_min), abs(self.model.force_max))

    @property
    def torque_scale(self) -> float:
        return max(abs(self.model.torque_min), abs(self.model.torque_max))

    def clip(self, u_f: float, u_t: float) -> np.ndarray:
        m = self.model
        return np.array([float(np.clip(u_f, m.force_min, m.force_max)),
                         float(np.clip(u_t, m.torque_min, m.torque_max))])

    # -- force/torque mode --------------------------------------------------------------------
    def encode(self, u: np.ndarray) -> list[float]:
        """u -> the 16 HIL_ACTUATOR_CONTROLS channels of mode "force_torque"."""
        controls = [0.0] * 16
        controls[0] = float(u[0]) / self.force_scale
        controls[1] = float(u[1]) / self.torque_scale
        return controls

    def check(self, controls) -> str | None:
        """None when the channels this mode uses are finite and in range, else what is wrong (one phrase)."""
        values = list(controls)
        for index, (name, low, high) in enumerate(CHANNEL_RANGES[self.mode]):
            v = float(values[index]) if index < len(values) else float("nan")
            if not (low - CHANNEL_TOLERANCE <= v <= high + CHANNEL_TOLERANCE):  # NaN fails too
                return f"channel {index} ({name}) = {v:g}, expected {low:g}..{high:g}"
        return None

    def decode(self, controls, x: np.ndarray) -> Command:
        """16 channels -> a Command, in this map's mode. Give it only channels that passed check()."""
        c = [float(v) for v in list(controls)[:4]] + [0.0] * 4
        if self.mode == "force_torque":
            return Command(self.clip(c[0] * self.force_scale, c[1] * self.torque_scale))
        return self.from_actuators(Actuators.clipped(c[0], c[1], c[2], c[3]), x)

    # -- actuator mode ---------------------------------------------------------------------------
    def from_actuators(self, a: Actuators, x: np.ndarray) -> Command:
        """Actuator positions -> a Command carrying them and their force/torque equivalent."""
        return Command(self.actuators(a.throttle, a.brake_left, a.brake_right, a.steering, x), a)

    def actuators(self, throttle: float, brake_left: float, brake_right: float, steering: float,
                  x: np.ndarray) -> np.ndarray:
        """Throttle, brakes (0..1) and steering (−1..1, right positive) -> u, never reversing under brakes."""
        m = self.model
        a = Actuators.clipped(throttle, brake_left, brake_right, steering)
        bl, br = a.brake_left, a.brake_right
        brake = 0.5 * (bl + br)
        theta, omega = float(x[4]), float(x[5])
        along = float(x[2]) * math.cos(theta) + float(x[3]) * math.sin(theta)  # forward speed [m/s]
        u_f = a.throttle * m.force_max
        stop_force = m.mass * max(along, 0.0) / self.dt + u_f  # what brings the speed to 0 in one step [N]
        u_f -= min(brake * abs(m.force_min), max(stop_force, 0.0))
        u_t = -a.steering * self.torque_scale + 0.5 * (bl - br) * self.torque_scale
        damping = -m.yaw_inertia * omega / self.dt  # torque that stops the yaw in one step [N m]
        u_t += brake * float(np.clip(damping, -self.torque_scale, self.torque_scale))
        return self.clip(u_f, u_t)

    def failsafe(self, x: np.ndarray) -> Command:
        """Idle thrust and full brakes on both sides, steering centred."""
        return self.from_actuators(IDLE_FULL_BRAKES, x)

    @staticmethod
    def check_manual(x_axis: int, r_axis: int) -> str | None:
        """None when MANUAL_CONTROL's x and r are usable, else what is wrong (one phrase)."""
        if not -MANUAL_AXIS_MAX <= x_axis <= MANUAL_AXIS_MAX:
            return f"MANUAL_CONTROL x = {x_axis}, expected -1000..1000"
        if not (-MANUAL_AXIS_MAX <= r_axis <= MANUAL_AXIS_MAX or r_axis == MANUAL_AXIS_ABSENT):
            return f"MANUAL_CONTROL r = {r_axis}, expected -1000..1000"
        return None

    def manual(self, x_axis: int, r_axis: int, x: np.ndarray) -> Command:
        """MANUAL_CONTROL axes (−1000..1000) -> a Command: x forward = throttle, x back = brakes, r = steering.
        Give it only axes that passed check_manual()."""
        fwd = x_axis / 1000.0
        steer = 0.0 if r_axis == MANUAL_AXIS_ABSENT else r_axis / 1000.0
        return self.from_actuators(Actuators.clipped(max(fwd, 0.0), max(-fwd, 0.0), max(-fwd, 0.0), steer), x)
