"""The EKF: exact with exact sensors, consistent (NEES) with noisy ones, and late measurements replayed."""

import dataclasses
import math

import numpy as np
import pytest
from nees_harness import NOISY, PARAMS, anees, run
from scipy import stats

from taxitest.dynamics import derivative_jacobians, rk4_step
from taxitest.estimation import CommandLog, Ekf, RawHold
from taxitest.interfaces import PlantState
from taxitest.perception import Perception
from taxitest.sensors import Measurement, SensorSpec

EXACT = SensorSpec(kind="noisy", gnss_sigma=0.0, gnss_velocity_sigma=0.0, heading_sigma=0.0, yaw_rate_sigma=0.0,
                   yaw_rate_bias_sigma=0.0, speed_sigma=0.0, speed_bias_sigma=0.0)


def test_zero_noise_gives_the_exact_state():
    out = run(spec=EXACT, seconds=30.0, truth_noise=0.0)
    worst = max(float(np.max(np.abs(truth - est))) for _, truth, est, _ in out)
    assert worst == 0.0  # the filter predicts with the plant's own RK4 step and sees no innovation


def test_zero_noise_with_latency_still_gives_the_exact_state():
    out = run(spec=dataclasses.replace(EXACT, gnss_latency=0.3), seconds=30.0, truth_noise=0.0)
    assert max(float(np.max(np.abs(truth - est))) for _, truth, est, _ in out) == 0.0


@pytest.mark.slow
def test_nees_stays_inside_its_95_percent_bounds_over_200_s():
    """Five independent 200 s runs (every sensor noisy, GNSS 100 ms late): the average NEES over the runs at
    each control step (Bar-Shalom's ANEES, 5·ANEES ~ χ²(30)) lies in its two-sided 95 % interval at ≥ 90 %
    of the 2000 steps, and its mean is near the state size 6."""
    runs = 5
    values = anees([run(spec=NOISY_NO_WALK, seed=s) for s in range(runs)])
    lo, hi = stats.chi2.ppf([0.025, 0.975], 6 * runs) / runs
    inside = np.mean((values >= lo) & (values <= hi))
    assert values.size == 2000
    assert inside >= 0.90, (inside, values.mean())
    assert 5.0 <= values.mean() <= 7.0


NOISY_NO_WALK = dataclasses.replace(NOISY, gnss_bias_walk=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("truth_noise", [3.0, 0.2])
def test_the_nees_check_catches_a_filter_whose_process_model_is_wrong(truth_noise):
    """The same check fails when the truth's process noise is 3x or 0.2x what the filter assumes."""
    runs = 5
    values = anees([run(spec=NOISY_NO_WALK, seed=s, seconds=100.0, truth_noise=truth_noise) for s in range(runs)])
    lo, hi = stats.chi2.ppf([0.025, 0.975], 6 * runs) / runs
    assert np.mean((values >= lo) & (values <= hi)) < 0.8


def test_the_estimate_is_better_than_the_raw_measurement():
    out = run(spec=NOISY_NO_WALK, seconds=60.0)
    err = np.array([math.hypot(*(truth[:2] - est[:2])) for _, truth, est, _ in out[50:]])
    assert np.sqrt(np.mean(err ** 2)) < 0.6 * NOISY.gnss_sigma * math.sqrt(2)


def _filter(spec=NOISY_NO_WALK):
    x0 = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    commands = CommandLog(PARAMS)
    commands.record(0, [0.6, 0.1])
    return Ekf(spec, PARAMS, 0.01, x0, Ekf.initial_covariance(spec), commands)


def test_a_late_measurement_is_replayed_into_the_same_result_as_one_on_time():
    """GNSS stamped 0.2 s arriving after heading and wheel reports of 0.25-0.4 s: the filter rolls back and
    re-processes, ending where a filter fed in stamp order ends."""
    meas = [Measurement("heading", 0.25, 0.25, (0.01,)), Measurement("wheel", 0.3, 0.3, (2.1,)),
            Measurement("gyro", 0.35, 0.35, (0.04,)), Measurement("gnss", 0.2, 0.45, (0.45, 0.02, 2.05, 0.1)),
            Measurement("heading", 0.4, 0.4, (0.02,))]
    late, ordered = _filter(), _filter()
    for m in meas[:3]:
        late.add(m)
    late.estimate(0.4)  # processed up to here before the GNSS fix arrives
    for m in meas[3:]:
        late.add(m)
    for m in sorted(meas, key=lambda m: m.stamp):
        ordered.add(m)
    z_late, p_late = late.estimate(0.5)
    z_ord, p_ord = ordered.estimate(0.5)
    assert np.array_equal(z_late, z_ord) and np.array_equal(p_late, p_ord)
    fresh = _filter()
    for m in meas[:3] + meas[4:]:
        fresh.add(m)
    assert not np.allclose(fresh.estimate(0.5)[0], z_late)  # the late fix did change the estimate


def test_the_transition_is_i_plus_f_delta_plus_half_its_square_of_the_dynamics_jacobian():
    """Φ's entries are written out in estimation.py; they are those of dynamics.derivative_jacobians' F."""
    ekf = _filter()
    rng = np.random.default_rng(4)
    for theta, u_f, delta in zip(rng.uniform(-4, 4, 20), rng.uniform(-3, 3, 20), rng.uniform(0.0, 0.3, 20)):
        fx, _ = derivative_jacobians(np.array([1.0, 2.0, 3.0, -1.0, theta, 0.2]), np.array([u_f, 0.5]), PARAMS)
        fd = fx * delta
        expected = np.eye(10)
        expected[:6, :6] += fd + 0.5 * (fd @ fd)
        lift = ekf._transition(theta, u_f, delta)
        assert lift[0, 0] == 1.0 and not lift[0, 1:].any() and not lift[1:, 0].any()
        np.testing.assert_allclose(lift[1:, 1:], expected, rtol=0.0, atol=1e-15)


def test_a_gnss_fix_folded_in_axis_by_axis_is_the_joint_kalman_update():
    spec = dataclasses.replace(NOISY_NO_WALK, gnss_bias_walk=0.1)
    rng = np.random.default_rng(2)
    a = rng.standard_normal((10, 10))
    P0 = a @ a.T / 10 + 0.01 * np.eye(10)  # every state correlated, the GNSS bias too
    x0 = np.array([1.0, 2.0, 0.5, -0.3, 0.2, 0.01])
    ekf = Ekf(spec, PARAMS, 0.01, x0, P0, CommandLog(PARAMS))
    y = np.array([1.4, 1.7, 0.6, -0.2])
    ekf.add(Measurement("gnss", 0.0, 0.0, tuple(y)))
    z, P = ekf.estimate(0.0)
    H = np.zeros((4, 10))
    H[[0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    H[0, 8] = H[1, 9] = 1.0
    R = np.diag([spec.gnss_sigma ** 2] * 2 + [spec.gnss_velocity_sigma ** 2] * 2)
    K = P0 @ H.T @ np.linalg.inv(H @ P0 @ H.T + R)
    z0 = np.concatenate([x0, np.zeros(4)])
    np.testing.assert_allclose(z, z0 + K @ (y - H @ z0), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(P, (np.eye(10) - K @ H) @ P0, rtol=0.0, atol=1e-12)


def test_the_command_log_applies_the_known_transport_delay():
    log = CommandLog(PARAMS, delay_steps=5)
    log.record(0, [1.0, 0.0])
    log.record(10, [2.0, 0.5])
    assert np.array_equal(log.at(3), [0.0, 0.0])  # nothing has reached the plant yet
    assert np.array_equal(log.at(5), [1.0, 0.0])
    assert np.array_equal(log.at(14), [1.0, 0.0])
    assert np.array_equal(log.at(15), [2.0, 0.5])
    log.record(11, [99.0, -99.0])
    assert np.array_equal(log.at(16), [PARAMS.force_max, PARAMS.torque_min])  # clipped like the plant


def test_raw_hold_keeps_the_latest_of_each_sensor_and_ignores_older_ones():
    hold = RawHold(np.zeros(6))
    hold.add(Measurement("gnss", 1.0, 1.1, (5.0, 6.0, 1.0, 2.0)))
    hold.add(Measurement("gnss", 0.8, 1.2, (0.0, 0.0, 0.0, 0.0)))  # older stamp, arrived later
    hold.add(Measurement("heading", 1.0, 1.0, (0.3,)))
    hold.add(Measurement("gyro", 1.0, 1.0, (0.02,)))
    x, _ = hold.estimate(1.2)
    assert np.array_equal(x, [5.0, 6.0, 1.0, 2.0, 0.3, 0.02])
    no_velocity = RawHold(np.zeros(6))
    no_velocity.add(Measurement("heading", 1.0, 1.0, (math.pi / 2,)))
    no_velocity.add(Measurement("wheel", 1.0, 1.0, (3.0,)))
    x, _ = no_velocity.estimate(1.0)
    assert x[2] == pytest.approx(0.0, abs=1e-12) and x[3] == pytest.approx(3.0)


def test_the_replay_history_covers_the_latency_and_stays_bounded_over_a_long_run():
    """Checkpoints are dropped once a second: the oldest kept is always older than the largest latency (a late
    fix can be replayed) and never older than that latency plus two seconds (memory does not grow)."""
    latency, dt = 0.5, 0.01
    spec = dataclasses.replace(NOISY, gnss_latency=latency)
    perception = Perception(spec, PARAMS, dt, seed=2)
    x = np.array([0.0, 0.0, 2.0, 0.0, 0.3, 0.05])
    perception.reset(PlantState(0.0, x.copy()))
    u = np.array([0.6, 0.0])
    ages, counts = [], []
    for k in range(1, 6001):  # 60 s
        x = np.array(rk4_step(x, u, dt, PARAMS))
        perception.observe(u, PlantState(k * dt, x.copy()))
        if k % 10 == 0:
            perception.measure(k * dt, PlantState(k * dt, x.copy()))
            checks = perception.estimator._checks
            ages.append(k * dt - checks[0][0] * dt)
            counts.append(len(checks))
    settled = ages[int(round((latency + 2.0) / 0.1)):]  # once the run is longer than the window
    assert min(settled) >= latency and max(ages) <= latency + 2.0 + 1e-9
    assert max(counts) <= 3 * (latency + 2.0) / 0.1  # a checkpoint per stamp: about 2 per control step


def test_an_estimate_asked_far_ahead_does_not_stop_the_history_being_dropped():
    """Whatever times estimate() is asked for (one far in the future, then the run's own), the history stays
    bounded: dropping it depends on the oldest checkpoint's age, not on a schedule."""
    ekf = _filter()
    ekf.add(Measurement("heading", 0.01, 0.01, (0.0,)))
    ekf.estimate(1000.0)  # ahead of the 600 s that follow
    for k in range(1, 6001):  # 600 s of heading reports at 10 Hz
        t = round(k * 0.1, 10)
        ekf.add(Measurement("heading", t, t, (0.0,)))
        ekf.estimate(t)
    assert len(ekf._checks) <= 3 * (NOISY_NO_WALK.max_latency + 2.0) / 0.1 and len(ekf._meas) <= len(ekf._checks)
