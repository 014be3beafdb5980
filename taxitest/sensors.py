"""What the aircraft's sensors report about the true state: GNSS, heading, yaw rate, wheel speed.

Each sensor samples the plant's true state x = [p_x, p_y, v_x, v_y, θ, ω] at its own rate (at the first
plant step on or after each of its sample instants) and delivers the measurement latency seconds later:

    GNSS       z = p + b_g + n_p           n_p ~ N(0, σ_p² I) per axis, b_g a random walk (σ_b [m/√s])
               z_v = v + n_v               Doppler velocity (optional), same rate and latency
    heading    z = θ + n_θ                 (dual-antenna GNSS or AHRS; no latency)
    gyro       z = ω + b_ω + n_ω           b_ω a turn-on bias drawn once per run, N(0, σ_bω²)
    wheel      z = v·e(θ) + b_s + n_s      speed along the heading; b_s a turn-on bias, N(0, σ_bs²)

All draws come from one numpy Generator per sensor, spawned from the scenario's seed
(np.random.SeedSequence(seed).spawn), so a run repeats exactly and adding a sensor does not change the
noise of the others. No global random state is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

SENSOR_NAMES = ("gnss", "heading", "gyro", "wheel", "bias")  # the order of the spawned generators
_NOT_NUMBERS = ("kind", "estimator", "gnss_velocity")  # SensorSpec's fields that are not a value or a rate


@dataclass(frozen=True)
class SensorSpec:
    """The scenario's [sensors] table (SI inside; the file gives degrees where it says so)."""

    kind: str = "perfect"  # "perfect": the controller reads the true state (today's behaviour) | "noisy"
    estimator: str = "ekf"  # "ekf" | "none" (the raw measurements, held between updates)
    gnss_sigma: float = 0.5  # [m] white noise per axis
    gnss_bias_walk: float = 0.0  # [m/√s] random-walk intensity of the GNSS bias
    gnss_rate_hz: float = 5.0
    gnss_latency: float = 0.1  # [s]
    gnss_velocity: bool = True  # the receiver reports velocity too
    gnss_velocity_sigma: float = 0.05  # [m/s] per axis
    heading_sigma: float = math.radians(0.5)  # [rad]
    heading_rate_hz: float = 10.0
    yaw_rate_sigma: float = math.radians(0.2)  # [rad/s]
    yaw_rate_bias_sigma: float = math.radians(0.05)  # [rad/s] 1σ turn-on bias
    yaw_rate_rate_hz: float = 10.0  # the gyro averaged to the estimator's rate
    speed_sigma: float = 0.05  # [m/s]
    speed_bias_sigma: float = 0.02  # [m/s] 1σ turn-on bias
    speed_rate_hz: float = 10.0
    accel_noise: float = 0.3  # EKF process noise: white acceleration [m/s² per √Hz]
    yaw_accel_noise: float = 0.1  # EKF process noise: white yaw acceleration [rad/s² per √Hz]

    def __post_init__(self):
        """A spec made in code meets the scenario reader's own bounds' signs: every number (sigmas, the walk, the
        latency, the process noises) finite and ≥ 0, every rate (*_rate_hz) finite and > 0 (a negative sigma or
        walk would be drawn as if positive, a zero rate would never sample)."""
        for f in fields(self):
            if f.name in _NOT_NUMBERS:
                continue
            value = getattr(self, f.name)
            if f.name.endswith("rate_hz"):
                if not (math.isfinite(value) and value > 0.0):
                    raise ValueError(f"SensorSpec.{f.name} = {value!r}; expected a finite rate > 0 [Hz]")
            elif not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SensorSpec.{f.name} = {value!r}; expected a finite value >= 0")

    @property
    def perfect(self) -> bool:
        return self.kind == "perfect"

    @property
    def max_latency(self) -> float:
        return self.gnss_latency


class Measurement(NamedTuple):
    """One sensor report: valid at stamp [s], known to the estimator from arrival [s]. A named tuple: a few
    are made every control step, at a third of a frozen dataclass's cost."""

    sensor: str  # gnss | heading | gyro | wheel
    stamp: float
    arrival: float
    z: tuple[float, ...]


class _Schedule:
    """Sample instants n/rate [s], each taken at the first plant step on or after it."""

    def __init__(self, rate_hz: float, dt: float):
        self.period = 1.0 / rate_hz
        self.slack = 1e-6 * dt  # plant times are k·dt in floats
        self.count = 0
        self.next = 0.0

    def due(self, t: float) -> bool:
        if t + self.slack < self.next:
            return False
        while self.next <= t + self.slack:
            self.count += 1
            self.next = self.count * self.period
        return True


class _Normals:
    """Standard normal draws of one generator, drawn BLOCK at a time: the same values in the same order as one
    draw at a time (numpy's Generator fills a block draw by draw; tests/sensing check it)."""

    BLOCK = 64

    def __init__(self, generator: np.random.Generator):
        self._generator = generator
        self._drawn: list[float] = []
        self._used = 0

    def take(self, n: int) -> list[float]:
        if self._used + n > len(self._drawn):
            self._drawn = self._drawn[self._used:] + self._generator.standard_normal(self.BLOCK).tolist()
            self._used = 0
        out = self._drawn[self._used:self._used + n]
        self._used += n
        return out


class SensorSuite:
    """Samples the true state at the plant steps where a sensor is due and returns what was measured there.

    sample(t, x) may be called every plant step: until the earliest sensor's next instant it returns at once;
    a caller may skip the call itself while t + slack < next_due (both [s])."""

    def __init__(self, spec: SensorSpec, seed: int, dt: float):
        self.spec = spec
        self.dt = dt
        gens = [np.random.Generator(np.random.PCG64(s)) for s in np.random.SeedSequence(seed).spawn(len(SENSOR_NAMES))]
        rng = dict(zip(SENSOR_NAMES, gens))
        self._gnss_noise, self._heading_noise, self._gyro_noise, self._wheel_noise = (
            _Normals(rng[name]) for name in ("gnss", "heading", "gyro", "wheel"))
        bias = rng["bias"]
        self.yaw_rate_bias = float(bias.normal(0.0, 1.0)) * spec.yaw_rate_bias_sigma  # [rad/s]
        self.speed_bias = float(bias.normal(0.0, 1.0)) * spec.speed_bias_sigma  # [m/s]
        self._walk = _Normals(bias)  # the GNSS bias walk's steps: the bias generator's draws after these two
        self.gnss_bias = [0.0, 0.0]  # [m], the random walk's state at _walk_t
        self._walk_t = 0.0
        self._gnss_at = _Schedule(spec.gnss_rate_hz, dt)
        self._heading_at = _Schedule(spec.heading_rate_hz, dt)
        self._gyro_at = _Schedule(spec.yaw_rate_rate_hz, dt)
        self._wheel_at = _Schedule(spec.speed_rate_hz, dt)
        self.slack = 1e-6 * dt  # as the schedules'
        self.next_due = 0.0  # [s] the earliest instant any sensor is due

    def sample(self, t: float, x: np.ndarray) -> list[Measurement]:
        """The measurements taken at plant time t [s] of the true state x."""
        if t + self.slack < self.next_due:
            return []
        s = self.spec
        out: list[Measurement] = []
        gnss_at, heading_at, gyro_at, wheel_at = self._gnss_at, self._heading_at, self._gyro_at, self._wheel_at
        px, py, vx, vy, theta, omega = x.tolist()
        if gnss_at.due(t):
            if s.gnss_bias_walk:  # the walk advanced over the time since the last fix
                scale = s.gnss_bias_walk * math.sqrt(max(t - self._walk_t, 0.0))
                n = self._walk.take(2)  # Generator.normal(0, scale) is 0 + scale n of its standard normal n
                self.gnss_bias[0] += 0.0 + scale * n[0]
                self.gnss_bias[1] += 0.0 + scale * n[1]
                self._walk_t = t
            n = self._gnss_noise.take(4)
            z = (px + self.gnss_bias[0] + s.gnss_sigma * n[0], py + self.gnss_bias[1] + s.gnss_sigma * n[1])
            if s.gnss_velocity:
                z += (vx + s.gnss_velocity_sigma * n[2], vy + s.gnss_velocity_sigma * n[3])
            out.append(Measurement("gnss", t, t + s.gnss_latency, z))
        if heading_at.due(t):
            n = self._heading_noise.take(1)[0]
            out.append(Measurement("heading", t, t, (theta + s.heading_sigma * n,)))
        if gyro_at.due(t):
            n = self._gyro_noise.take(1)[0]
            out.append(Measurement("gyro", t, t, (omega + self.yaw_rate_bias + s.yaw_rate_sigma * n,)))
        if wheel_at.due(t):
            n = self._wheel_noise.take(1)[0]
            along = vx * math.cos(theta) + vy * math.sin(theta)
            out.append(Measurement("wheel", t, t, (along + self.speed_bias + s.speed_sigma * n,)))
        self.next_due = min(gnss_at.next, heading_at.next, gyro_at.next, wheel_at.next)
        return out
