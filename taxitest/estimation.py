"""State estimation for the controller: an extended Kalman filter on the unicycle model, or raw hold.

EKF state (10): z = [p_x, p_y, v_x, v_y, θ, ω, b_ω, b_s, b_gx, b_gy]: the unicycle state of
taxitest.dynamics, the gyro and wheel-speed turn-on biases (random constants) and the GNSS bias
(a random walk). Measurement models are the sensors' (taxitest.sensors); the heading innovation is
wrapped to (−π, π].

Prediction. The mean follows taxitest.dynamics.rk4_step_floats in the plant's own step dt with the commands the
controller sent (clipped to the model's bounds like the unicycle plant, shifted by the known transport
delay), so with exact sensors on the unicycle plant the estimate is the true state to the last bit.
The covariance uses one Jacobian per interval between measurement times: Φ = I + FΔ + (FΔ)²/2 with
F = ∂f/∂x (dynamics.derivative_jacobians) at the interval's start, which differs from I only in the 6 × 6
motion block (the biases are constants or a random walk), and the white-noise process model

    Q_pv = q_a [[Δ³/3, Δ²/2], [Δ²/2, Δ]] per axis (p, v),  Q_θω = q_α [[Δ³/3, Δ²/2], [Δ²/2, Δ]],
    Q_bg = σ_walk² Δ I,

where q_a = accel_noise² [m²/s³] and q_α = yaw_accel_noise² [rad²/s⁵] stand for what the model leaves
out (the crosswind, the plant's own response to the commands).

Tuning (the defaults, sensors.accel_noise = 0.3 m/s²/√Hz and sensors.yaw_accel_noise = 0.1 rad/s²/√Hz):
on the JSBSim c172p the adapter realises the model's acceleration to within ~0.2-0.3 m/s² (spool lag)
and its yaw rate lags the command by 0.1·u s; both are covered by these intensities. Measurement noise
covariances are the sensors' own sigmas; the initial covariance is theirs at the first fix.

Updates. Every measurement is folded in as scalar updates, one row of H at a time (GNSS: x, y, then the
velocity's two axes): the noises are independent, so this is the joint update without a matrix inverse.

Latency (buffer and replay). Measurements are kept sorted by their stamp (the time they are valid
for), with a checkpoint (mean, covariance) after each stamp. A measurement arriving late (GNSS,
latency seconds) rolls the filter back to the last checkpoint before its stamp and re-processes
everything after it in stamp order, so the result is that of a filter that had every measurement on
time. A checkpoint holds the filter's array itself (every step makes a new one), so keeping it costs no
copy. When the oldest is two seconds older than the largest latency, checkpoints older than that latency plus
one second are dropped (about once a second).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from taxitest.dynamics import ModelParams, rk4_step_floats
from taxitest.frames import wrap_angle
from taxitest.sensors import Measurement, SensorSpec

N = 10  # EKF state size
I_BW, I_BS, I_BG = 6, 7, 8  # indices of the gyro bias, wheel-speed bias, GNSS bias (x; y at +1)
MIN_VARIANCE = 1e-12  # floor on measurement variances: exact sensors still give an invertible S
KEEP_S = 1.0  # [s] history kept beyond the largest latency


class CommandLog:
    """The commands sent to the plant, one per plant step, stored where they change (plant steps k)."""

    def __init__(self, params: ModelParams, delay_steps: int = 0):
        self.params = params
        self.delay_steps = int(delay_steps)
        self._k: list[int] = []
        self._u: list[tuple[float, float]] = []
        self._last: list[float] = []

    def record(self, k: int, u) -> None:
        """The command u sent at plant step k (held from k dt to (k+1) dt), clipped like the unicycle plant."""
        values = u.tolist() if isinstance(u, np.ndarray) else [float(u[0]), float(u[1])]
        if values == self._last:  # the common case, a held command (NaN never equals: recorded each step)
            return
        self._last = values
        sent = (values[0], values[1])
        p = self.params
        applied = (min(max(sent[0], p.force_min), p.force_max), min(max(sent[1], p.torque_min), p.torque_max))
        k = k + self.delay_steps
        if self._u and self._u[-1] == applied:
            return
        if self._k and self._k[-1] == k:
            self._u[-1] = applied
            return
        self._k.append(k)
        self._u.append(applied)

    def at(self, k: int) -> np.ndarray:
        """The command acting during plant step k (zero before the first)."""
        i = bisect.bisect_right(self._k, k) - 1
        return np.array(self._u[i] if i >= 0 else (0.0, 0.0))

    def segments(self, k_from: int, k_to: int):
        """(u, number of steps) pieces of constant command covering plant steps k_from .. k_to − 1."""
        ks, us = self._k, self._u
        i = bisect.bisect_right(ks, k_from) - 1
        k = k_from
        while k < k_to:
            end = ks[i + 1] if i + 1 < len(ks) else k_to
            end = min(end, k_to)
            yield (us[i] if i >= 0 else (0.0, 0.0)), end - k
            k = end
            i += 1

    def drop_before(self, k: int) -> None:
        """Forget the segments wholly before step k (the one acting at k stays)."""
        i = bisect.bisect_right(self._k, k) - 1
        if i > 0:
            del self._k[:i], self._u[:i]


class Ekf:
    """The EKF with buffer-and-replay for late measurements. estimate(t) gives the unicycle state at t.

    The filter's state is one (N + 1) × N array [mean; covariance]: a scalar update is then a single rank-one
    change of both, and a prediction one product diag(1, Φ) [z; P] Φᵀ (its first row, Φ z, is then replaced
    by the RK4 mean)."""

    def __init__(self, spec: SensorSpec, params: ModelParams, dt: float, x0: np.ndarray, P0: np.ndarray,
                 commands: CommandLog, t0: float = 0.0):
        self.spec = spec
        self.params = params
        self.dt = float(dt)
        self.commands = commands
        self.q_a = spec.accel_noise ** 2
        self.q_alpha = spec.yaw_accel_noise ** 2
        self.q_walk = spec.gnss_bias_walk ** 2
        self.keep = spec.max_latency + KEEP_S
        self._r_gnss = max(spec.gnss_sigma ** 2, MIN_VARIANCE)
        self._r_vel = max(spec.gnss_velocity_sigma ** 2, MIN_VARIANCE)
        self._r_heading = max(spec.heading_sigma ** 2, MIN_VARIANCE)
        self._r_gyro = max(spec.yaw_rate_sigma ** 2, MIN_VARIANCE)
        self._r_wheel = max(spec.speed_sigma ** 2, MIN_VARIANCE)
        self._friction = params.friction / params.mass  # k = f0/m [1/s], as dynamics.derivative_jacobians forms it
        self._lift = np.eye(N + 1)
        self._q: dict[int, np.ndarray] = {}  # Q (as rows 1.. of an (N + 1) × N array) by interval length in steps
        state = np.zeros((N + 1, N))
        state[0, :6] = x0
        state[1:] = P0
        # checkpoints: (plant step, [mean; covariance], how many measurements (counted from the run's first) are in)
        self._checks: list[tuple[int, np.ndarray, int]] = [(self._step(t0), state, 0)]
        self._meas: list[Measurement] = []  # sorted by stamp; the first is the run's _dropped-th
        self._stamps: list[float] = []
        self._dropped = 0
        self._new = False

    @staticmethod
    def initial_covariance(spec: SensorSpec) -> np.ndarray:
        """P0: the first fix's uncertainty (the sensors' sigmas; biases at their prior)."""
        vel = spec.gnss_velocity_sigma if spec.gnss_velocity else max(spec.speed_sigma, 0.1)
        sig = [spec.gnss_sigma, spec.gnss_sigma, vel, vel, spec.heading_sigma, spec.yaw_rate_sigma,
               spec.yaw_rate_bias_sigma, spec.speed_bias_sigma, 0.0, 0.0]
        return np.diag(np.square(sig))

    def _step(self, t: float) -> int:
        return int(round(t / self.dt))

    # -- input -------------------------------------------------------------------------------------
    def add(self, m: Measurement) -> None:
        """A measurement that has arrived (its stamp may be older than earlier ones)."""
        i = bisect.bisect_right(self._stamps, m.stamp)
        self._stamps.insert(i, m.stamp)
        self._meas.insert(i, m)
        checks, i = self._checks, i + self._dropped
        while len(checks) > 1 and checks[-1][2] > i:  # a checkpoint that folded in a later measurement
            checks.pop()
        self._new = True

    # -- output ------------------------------------------------------------------------------------
    def estimate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(mean (10,), covariance (10, 10)) at time t [s], every arrived measurement folded in."""
        if self._new:
            self._replay()
        if self._checks[0][0] < self._step(t - self.keep - KEEP_S):  # about once a second: the history kept is
            self._prune(t)  # the window plus at most that second, whatever the times asked
        k, state, _ = self._checks[-1]
        state = self._predict(state, k, self._step(t))
        return state[0], state[1:]

    def _replay(self) -> None:
        k, state, n = self._checks[-1]
        meas, stamps, dropped = self._meas, self._stamps, self._dropped
        n -= dropped
        total = len(meas)
        while n < total:
            stamp = stamps[n]
            group_end = bisect.bisect_right(stamps, stamp, lo=n)
            k_m = max(self._step(stamp), k)
            state = self._predict(state, k, k_m)
            for m in meas[n:group_end]:
                state = self._update(state, m)
            k, n = k_m, group_end
            self._checks.append((k, state, n + dropped))
        self._new = False

    def _prune(self, t: float) -> None:
        """Drop checkpoints (and measurements) older than the replay window, keeping one before it."""
        horizon = self._step(t - self.keep)
        checks = self._checks
        cut = 0
        while cut + 1 < len(checks) and checks[cut + 1][0] <= horizon:
            cut += 1
        if cut == 0:
            return
        del checks[:cut]
        drop = checks[0][2] - self._dropped
        del self._meas[:drop], self._stamps[:drop]
        self._dropped += drop
        self.commands.drop_before(checks[0][0])

    # -- the filter --------------------------------------------------------------------------------
    def _predict(self, state: np.ndarray, k_from: int, k_to: int) -> np.ndarray:
        if k_to <= k_from:
            return state
        dt, params = self.dt, self.params
        x = state[0, :6].tolist()
        theta = x[4]
        u_f = None
        for u, n in self.commands.segments(k_from, k_to):
            if u_f is None:
                u_f = u[0]  # the command at the interval's start, for the Jacobian
            x = rk4_step_floats(x, u[0], u[1], dt, params, 0.0, 0.0, n)
        steps = k_to - k_from
        lift = self._transition(theta, u_f, steps * dt)
        out = lift @ state @ lift[1:, 1:].T  # rows: Φ z (replaced below), Φ P Φᵀ
        out += self._process_noise(steps)
        out[0, :6] = x  # Φ leaves the biases as they are: out[0, 6:] is z's
        return out

    def _transition(self, theta: float, u_f: float, delta: float) -> np.ndarray:
        """diag(1, Φ), Φ = I + FΔ + (FΔ)²/2 over Δ [s], F = ∂f/∂x of dynamics.derivative_jacobians at (θ, u_F): F's
        non-zero entries are ∂ṗ/∂v = I, ∂v̇/∂v = −k I, ∂v̇/∂θ = (u_F/m)(−sin θ, cos θ), ∂θ̇/∂ω = 1; Φ's entries
        are written out in the order numpy forms I + FΔ + ½ (FΔ)(FΔ), the same floats without 6×6 products."""
        d = delta
        m = self.params.mass
        fk = -self._friction * d  # (FΔ)_vv
        fa = -u_f * math.sin(theta) / m * d  # (FΔ)_{vx θ}
        fb = u_f * math.cos(theta) / m * d  # (FΔ)_{vy θ}
        lift = self._lift.copy()
        phi = lift[1:, 1:]  # a view: Φ's entries that differ from I's
        phi[0, 2] = phi[1, 3] = d + 0.5 * (d * fk)  # p from v
        phi[0, 4], phi[1, 4] = 0.5 * (d * fa), 0.5 * (d * fb)  # p from θ
        phi[2, 2] = phi[3, 3] = (1.0 + fk) + 0.5 * (fk * fk)  # v from v
        phi[2, 4], phi[3, 4] = fa + 0.5 * (fk * fa), fb + 0.5 * (fk * fb)  # v from θ
        phi[2, 5], phi[3, 5] = 0.5 * (fa * d), 0.5 * (fb * d)  # v from ω
        phi[4, 5] = d  # θ from ω
        return lift

    def _process_noise(self, steps: int) -> np.ndarray:
        """Q over an interval of steps plant steps (module docstring) below a zero row, made once per length."""
        q = self._q.get(steps)
        if q is None:
            d = steps * self.dt
            powers = (d ** 3 / 3.0, d * d / 2.0, d)
            q = np.zeros((N + 1, N))
            for intensity, (i, j) in ((self.q_a, (0, 2)), (self.q_a, (1, 3)), (self.q_alpha, (4, 5))):
                q[1 + i, i], q[1 + i, j], q[1 + j, i], q[1 + j, j] = (
                    intensity * powers[0], intensity * powers[1], intensity * powers[1], intensity * powers[2])
            q[1 + I_BG, I_BG] = q[2 + I_BG, I_BG + 1] = self.q_walk * powers[2]
            self._q[steps] = q
        return q

    def _update(self, state: np.ndarray, m: Measurement) -> np.ndarray:
        """One measurement as scalar updates (GNSS: each axis of position, then of velocity, in turn; their noises
        are independent, so this is the joint update without a matrix inverse). col = [z; P] hᵀ: its first entry
        is h z, the rest P hᵀ (so P's (j, i) entry of a column is col[1 + j])."""
        kind = m.sensor
        if kind == "heading":
            col = state[:, 4]
            return _fold(state, col, self._r_heading + col.item(5), wrap_angle(m.z[0] - col.item(0)))
        if kind == "gyro":
            col = state[:, 5] + state[:, I_BW]
            return _fold(state, col, self._r_gyro + col.item(6) + col.item(1 + I_BW), m.z[0] - col.item(0))
        if kind == "wheel":
            _, _, vx, vy, theta = state[0, :5].tolist()
            c, s = math.cos(theta), math.sin(theta)
            g = -vx * s + vy * c
            col = state @ np.array((0.0, 0.0, c, s, g, 0.0, 0.0, 1.0, 0.0, 0.0))
            predicted = vx * c + vy * s + state.item(0, I_BS)
            p_vx, p_vy, p_theta, _, _, p_bs = col[3:9].tolist()  # P hᵀ's entries where h is not zero
            return _fold(state, col, self._r_wheel + c * p_vx + s * p_vy + g * p_theta + p_bs, m.z[0] - predicted)
        if kind == "gnss":
            for axis in (0, 1):
                b = I_BG + axis
                col = state[:, axis] + state[:, b]
                h = col.tolist()
                state = _fold(state, col, h[1 + axis] + h[1 + b] + self._r_gnss, m.z[axis] - h[0])
            if len(m.z) == 4:
                for axis in (2, 3):
                    col = state[:, axis]
                    state = _fold(state, col, col.item(1 + axis) + self._r_vel, m.z[axis] - col.item(0))
            return state
        raise ValueError(f"unknown sensor {kind!r}")


def _fold(state: np.ndarray, col: np.ndarray, s: float, innovation: float) -> np.ndarray:
    """A scalar measurement with row h folded into state = [z; P], given col = state hᵀ, s = h P hᵀ + r and the
    innovation ν: z ← z + ν P hᵀ / s, P ← P − (P hᵀ / s) (P hᵀ)ᵀ, one rank-one change (a new array:
    checkpoints keep the old one)."""
    w = col / s
    w[0] = -innovation / s
    return state - w[:, None] * col[1:]


class RawHold:
    """No estimator: the latest raw measurement of each quantity, held until the next one arrives.

    Position from GNSS (with its bias and latency), velocity from the GNSS Doppler velocity or, without
    it, the wheel speed along the measured heading; heading and yaw rate as measured. Until a sensor
    reports, its part of the state stays at the start state.
    """

    def __init__(self, x0: np.ndarray):
        self._x = np.array(x0, dtype=float)
        self._wheel_speed: float | None = None
        self._gnss_velocity = False
        self._latest: dict[str, float] = {}

    def add(self, m: Measurement) -> None:
        if m.stamp < self._latest.get(m.sensor, -math.inf):
            return  # older than what is held
        self._latest[m.sensor] = m.stamp
        x = self._x
        if m.sensor == "gnss":
            x[0], x[1] = m.z[0], m.z[1]
            if len(m.z) == 4:
                x[2], x[3] = m.z[2], m.z[3]
                self._gnss_velocity = True
        elif m.sensor == "heading":
            x[4] = m.z[0]
        elif m.sensor == "gyro":
            x[5] = m.z[0]
        elif m.sensor == "wheel":
            self._wheel_speed = m.z[0]
        if not self._gnss_velocity and self._wheel_speed is not None:
            x[2] = self._wheel_speed * math.cos(x[4])
            x[3] = self._wheel_speed * math.sin(x[4])

    def estimate(self, t: float) -> tuple[np.ndarray, None]:
        return self._x.copy(), None
