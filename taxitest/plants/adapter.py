"""The force/torque adapter: the controller's unicycle commands -> throttle, brakes, nosewheel steering.

The controller designs on the unicycle (DESIGN.md) with mass m, inertia I, drag f0. For aircraft the
descriptors use m = I = 1, so u_F is a commanded longitudinal acceleration [m/s²] and u_τ a commanded
yaw acceleration [rad/s²]. The adapter makes the aircraft behave like that model.

Longitudinal (speed u along the body axis [m/s], measured acceleration a [m/s²]):

    a_model = (u_F − f0 u) / m                       the acceleration the model predicts (dynamics.acceleration)
    u_ref  += a_model dt, u_ref ← u on a new command  the model's speed over one command hold
    a_des   = a_model + k_u (u_ref − u) + k_i ∫(u_ref − u) dt
    a_prop  = a_des + r(u),  r(u) = r0 + r2 u²        resistance (rolling, aero) from coast-down
    a_prop ≥ A_T(0): throttle = A_T⁻¹(a_prop), brakes 0
    a_prop < A_T(0): throttle 0, brake = A_B⁻¹(A_T(0) − a_prop)

The aircraft follows the model's a_model for any f0: the descriptors' f0 is the tyre side grip of
the model (large, see taxitest/calibration.py), not the aircraft's drag, which r(u) compensates.
A_T(thr) [m/s²] is the static thrust map divided by the mass (jets: A_idle + (A_max − A_idle) thr²),
A_B(b) [m/s²] the braking deceleration map; both are piecewise linear tables from calibration,
monotone, and their inverses saturate at the table ends. Engine spool lag is left to the feedback
terms (the integral is frozen while an actuator is saturated: anti-windup). Standstill: when
u < u_stop and u_F ≤ 0 the brakes hold (hold_brake) and the throttle idles, so there is no
idle creep; u_ref and the integral reset.

Lateral (yaw rate ω [rad/s], counter-clockwise positive):

    ω_ref  += (u_τ / I) dt, ω_ref ← ω on a new command, |ω_ref| ≤ ω_max
    ω_ff    = ω_ref + τ(u) u_τ / I,  τ(u) = c_τ u    lead over the aircraft's yaw lag
    δ_ff    = atan(ω_ff (L + K u²) / u)              inverted bicycle model with understeer K [s²/m]
    δ       = δ_ff + k_r (ω_ref − ω) + k_ri ∫(ω_ref − ω) dt,  |δ| ≤ δ_max
    steer_cmd = −δ / δ_max                           JSBSim steers right for a positive command

with u floored at u_min in the feedforward. "A new command" is the start of a hold, which the plant is
told (begin_hold, from Plant.begin_hold: the runner at every control step, even when u equals the last
command, as it does at saturation or after float32 encoding); u_ref and ω_ref are the model's own
prediction over one hold, started from the measured state.

Why the lead term: the model's yaw is an integrator (ω̇ = u_τ / I) but the aircraft's yaw rate
follows the steering with a first-order lag τ(u) ≈ c_τ u (c_τ = yaw_lag_s2_per_m, calibrated; 0.37 s
for the c172p at 3 m/s). Without compensation ω trails the ramp ω_ref by τ u_τ / I, and because ω_ref
restarts from the measured ω at every new command that lag is never made up: the MPC sees its yaw
commands take effect late and over-corrects, a heading limit cycle at the yaw-rate bound (seen on the
c172p: ±0.3 rad swings that grew until the corridor CBF went infeasible). For a first-order lag with
ω = ω_ref at the start of the hold, steering for ω_ref + τ ω̇_ref makes ω follow the ramp exactly.
c_τ = 0 gives the plain feedforward.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from taxitest.dynamics import ModelParams, acceleration
from taxitest.errors import InputError


@dataclass(frozen=True)
class MonotoneMap:
    """A piecewise-linear increasing map y(x) on [x0, xn], saturating outside; invertible."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]

    def __post_init__(self):
        xs, ys = np.asarray(self.xs, float), np.asarray(self.ys, float)
        if xs.size < 2 or xs.size != ys.size or np.any(np.diff(xs) <= 0) or np.any(np.diff(ys) <= 0):
            raise InputError(f"map needs ≥ 2 points, strictly increasing in both columns; got {self.xs} -> {self.ys}")

    def __call__(self, x: float) -> float:
        return _interp(x, self.xs, self.ys)

    def inverse(self, y: float) -> float:
        return _interp(y, self.ys, self.xs)


def _interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """np.interp for one scalar on a short table, in plain Python (np.interp costs ~3 µs per scalar call)."""
    if x <= xs[0]:
        return float(ys[0])
    if x >= xs[-1]:
        return float(ys[-1])
    i = bisect.bisect_right(xs, x)
    x0, x1, y0, y1 = xs[i - 1], xs[i], ys[i - 1], ys[i]
    return float(y0 + (y1 - y0) * (x - x0) / (x1 - x0))


@dataclass(frozen=True)
class AdapterParams:
    """Plant-side numbers the adapter needs (from the descriptor's [jsbsim] and [model] tables)."""

    model: ModelParams  # the controller's model: m, I, f0 and |ω_ref| ≤ max_yaw_rate [rad/s]
    thrust_accel: MonotoneMap  # throttle [0..1] -> propulsive acceleration [m/s²]
    brake_decel: MonotoneMap  # brake [0..1] -> deceleration [m/s²]
    resistance: tuple[float, float]  # r0 [m/s²], r2 [1/m]: r(u) = r0 + r2 u²
    wheelbase: float  # L [m]
    max_steer: float  # δ_max [rad]
    understeer: float  # K [s²/m]
    yaw_lag: float = 0.0  # c_τ [s²/m]: yaw-rate time constant per unit speed (lead term)
    speed_gain: float = 1.0  # k_u [1/s]
    speed_integral: float = 0.3  # k_i [1/s²]
    yaw_gain: float = 0.5  # k_r [rad per rad/s]
    yaw_integral: float = 1.0  # k_ri [rad per rad]
    hold_brake: float = 1.0  # brake command at standstill
    stop_speed: float = 0.2  # u_stop [m/s]
    min_steer_speed: float = 0.5  # u_min [m/s]


@dataclass
class AdapterOutput:
    throttle: float
    brake: float
    steer_cmd: float  # [-1, 1]
    a_model: float  # [m/s²]
    u_ref: float  # [m/s]
    omega_ref: float  # [rad/s]


class Adapter:
    """Turns (u_F, u_τ) into actuator commands each plant step; keeps the inner loops' state."""

    def __init__(self, params: AdapterParams, dt: float):
        self.p = params
        self.dt = dt
        self._idle = params.thrust_accel(0.0)  # A_T(0) [m/s²]
        self.reset(0.0, 0.0)

    def reset(self, speed: float, omega: float) -> None:
        self._new_hold = True  # the first step after a reset starts a hold
        self._u_ref = speed
        self._w_ref = omega
        self._speed_int = 0.0
        self._yaw_int = 0.0

    def begin_hold(self) -> None:
        """The next step starts a new hold of a command: u_ref and ω_ref restart from the measured state."""
        self._new_hold = True

    def step(self, u_cmd: np.ndarray, speed: float, omega: float) -> AdapterOutput:
        """Actuator commands for this step from the held command, speed u [m/s] and yaw rate ω [rad/s]."""
        return AdapterOutput(*self.commands(u_cmd, speed, omega))

    def commands(self, u_cmd, speed: float, omega: float) -> tuple[float, float, float, float, float, float]:
        """step() as a plain tuple (throttle, brake, steer_cmd, a_model, u_ref, omega_ref): the plant's every step."""
        u_f, u_tau = float(u_cmd[0]), float(u_cmd[1])
        if self._new_hold:
            self._u_ref, self._w_ref = speed, omega
            self._new_hold = False
        a_model = acceleration(speed, 1.0, u_f, self.p.model)  # along the heading: v = u e, e·e = 1
        throttle, brake = self._longitudinal(a_model, u_f <= 0.0, speed)
        steer = self._lateral(u_tau, speed, omega)
        return throttle, brake, steer, a_model, self._u_ref, self._w_ref

    # The loops clip with conditional expressions, not min/max (0.35 µs for min(max(x, lo), hi), 0.04 µs as
    # written): max(a, b) is b only when b > a, min(a, b) b only when b < a, so the floats are the same, NaN included.
    def _longitudinal(self, a_model: float, no_push: bool, speed: float) -> tuple[float, float]:
        p, dt = self.p, self.dt
        if speed < p.stop_speed and no_push:
            self._u_ref, self._speed_int = 0.0 if 0.0 > speed else speed, 0.0
            return 0.0, p.hold_brake
        u_ref = self._u_ref + a_model * dt
        self._u_ref = u_ref = 0.0 if 0.0 > u_ref else u_ref
        error = u_ref - speed
        a_des = a_model + p.speed_gain * error + p.speed_integral * self._speed_int
        r0, r2 = p.resistance
        a_prop = a_des + r0 + r2 * speed * speed
        idle = self._idle
        if a_prop >= idle:
            thrust = p.thrust_accel
            throttle, brake = _interp(a_prop, thrust.ys, thrust.xs), 0.0  # thrust.inverse(a_prop)
            saturated = a_prop >= thrust.ys[-1]
        else:
            decel = idle - a_prop
            brakes = p.brake_decel
            throttle, brake = 0.0, _interp(decel, brakes.ys, brakes.xs)  # brakes.inverse(decel)
            saturated = decel >= brakes.ys[-1]
        if not saturated:
            self._speed_int += error * dt
        throttle = 0.0 if 0.0 > throttle else throttle
        brake = 0.0 if 0.0 > brake else brake
        return 1.0 if 1.0 < throttle else throttle, 1.0 if 1.0 < brake else brake

    def _lateral(self, u_tau: float, speed: float, omega: float) -> float:
        p, dt = self.p, self.dt
        inertia, w_max = p.model.yaw_inertia, p.model.max_yaw_rate
        w_ref = self._w_ref + u_tau / inertia * dt
        w_ref = -w_max if -w_max > w_ref else w_ref
        self._w_ref = w_ref = w_max if w_max < w_ref else w_ref
        u = p.min_steer_speed
        u = u if u > speed else speed  # max(speed, u_min)
        w_ff = w_ref + p.yaw_lag * u * u_tau / inertia
        delta_ff = math.atan(w_ff * (p.wheelbase + p.understeer * u * u) / u)
        error = w_ref - omega
        delta = delta_ff + p.yaw_gain * error + p.yaw_integral * self._yaw_int
        max_steer = p.max_steer
        if abs(delta) < max_steer and speed >= p.stop_speed:
            self._yaw_int += error * dt
        delta = -max_steer if -max_steer > delta else delta
        delta = max_steer if max_steer < delta else delta
        return -delta / max_steer
