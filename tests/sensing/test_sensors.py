"""The sensor models: rates, latency, noise levels and biases, and seeded, private random streams."""

import math

import numpy as np
import pytest

from taxitest.sensors import SensorSpec, SensorSuite

DT = 0.01
NOISY = SensorSpec(kind="noisy")


def _collect(spec, seconds=20.0, seed=3, x=None):
    suite = SensorSuite(spec, seed, DT)
    x = np.array([10.0, -5.0, 2.0, 1.0, 0.4, 0.05]) if x is None else x
    out = []
    for k in range(int(round(seconds / DT)) + 1):
        out += suite.sample(k * DT, x)
    return suite, out


def test_each_sensor_reports_at_its_rate_and_gnss_arrives_after_its_latency():
    spec = SensorSpec(kind="noisy", gnss_rate_hz=5.0, gnss_latency=0.1, heading_rate_hz=10.0, yaw_rate_rate_hz=20.0,
                      speed_rate_hz=10.0)
    _, out = _collect(spec, seconds=10.0)
    counts = {name: sum(m.sensor == name for m in out) for name in ("gnss", "heading", "gyro", "wheel")}
    assert counts == {"gnss": 51, "heading": 101, "gyro": 201, "wheel": 101}  # 0 s to 10 s inclusive
    gnss = [m for m in out if m.sensor == "gnss"]
    assert np.allclose(np.diff([m.stamp for m in gnss]), 0.2)
    assert all(abs(m.arrival - m.stamp - 0.1) < 1e-12 for m in gnss)
    assert all(m.arrival == m.stamp for m in out if m.sensor != "gnss")


def test_a_rate_that_is_not_a_divisor_of_the_plant_rate_samples_at_the_next_plant_step():
    spec = SensorSpec(kind="noisy", gnss_rate_hz=3.0)
    _, out = _collect(spec, seconds=3.0)
    stamps = [m.stamp for m in out if m.sensor == "gnss"]
    assert len(stamps) == 10
    assert np.allclose(stamps, [math.ceil(n / 3.0 / DT - 1e-6) * DT for n in range(10)])


def test_noise_levels_and_biases_match_the_spec():
    x = np.array([10.0, -5.0, 2.0, 1.0, 0.4, 0.05])
    spec = SensorSpec(kind="noisy", gnss_rate_hz=100.0, heading_rate_hz=100.0, yaw_rate_rate_hz=100.0,
                      speed_rate_hz=100.0, yaw_rate_bias_sigma=math.radians(1.0), speed_bias_sigma=0.3)
    suite, out = _collect(spec, seconds=200.0, x=x)

    def errors(name, truth):
        return np.array([m.z for m in out if m.sensor == name]) - truth

    gnss = errors("gnss", [x[0], x[1], x[2], x[3]])
    assert np.allclose(gnss[:, :2].std(axis=0), spec.gnss_sigma, rtol=0.05)
    assert np.allclose(gnss[:, 2:].std(axis=0), spec.gnss_velocity_sigma, rtol=0.05)
    assert np.allclose(gnss.mean(axis=0), 0.0, atol=0.02)
    heading = errors("heading", [x[4]])
    assert abs(heading.std() - spec.heading_sigma) < 0.05 * spec.heading_sigma
    gyro = errors("gyro", [x[5]])
    assert abs(gyro.mean() - suite.yaw_rate_bias) < 4 * spec.yaw_rate_sigma / math.sqrt(gyro.size)
    assert suite.yaw_rate_bias != 0.0
    along = x[2] * math.cos(x[4]) + x[3] * math.sin(x[4])
    wheel = errors("wheel", [along])
    assert abs(wheel.mean() - suite.speed_bias) < 4 * spec.speed_sigma / math.sqrt(wheel.size)
    assert abs(wheel.std() - spec.speed_sigma) < 0.05 * spec.speed_sigma


def test_gnss_bias_walk_grows_like_its_intensity():
    walk = 0.1  # [m/√s]
    finals = []
    for seed in range(200):
        suite = SensorSuite(SensorSpec(kind="noisy", gnss_bias_walk=walk, gnss_sigma=0.0), seed, DT)
        for k in range(0, 10001, 20):  # 100 s at the GNSS rate
            suite.sample(k * DT, np.zeros(6))
        finals.append(suite.gnss_bias[0])
    assert abs(np.std(finals) - walk * math.sqrt(100.0)) < 0.15 * walk * math.sqrt(100.0)


def test_the_gnss_bias_walk_steps_are_the_bias_generators_normal_draws_after_the_turn_on_biases():
    """The walk's steps come from a block of standard normals: the same floats as Generator.normal(0, σ√Δt, 2)
    drawn fix by fix after the two turn-on biases (past block ends; the first fix's Δt is 0)."""
    walk, seed = 0.05, 4
    suite = SensorSuite(SensorSpec(kind="noisy", gnss_bias_walk=walk, gnss_sigma=0.0, gnss_rate_hz=5.0), seed, DT)
    bias = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(5)[4]))
    bias.normal(0.0, 1.0), bias.normal(0.0, 1.0)  # the gyro's and the wheel's turn-on biases
    expected, last = [0.0, 0.0], 0.0
    fixes = 0
    for k in range(0, 8001, 20):  # 80 s at the GNSS rate: 401 fixes, 802 draws, past twelve blocks
        t = k * DT
        suite.sample(t, np.zeros(6))
        step = bias.normal(0.0, walk * math.sqrt(max(t - last, 0.0)), 2)
        expected[0] += float(step[0])
        expected[1] += float(step[1])
        last = t
        fixes += 1
        assert suite.gnss_bias == expected, t
    assert fixes * 2 > 12 * 64


def test_the_seed_decides_every_draw_and_the_global_random_state_plays_no_part():
    _, a = _collect(NOISY, seed=7)
    np.random.seed(12345)
    np.random.standard_normal(100)
    _, b = _collect(NOISY, seed=7)
    _, c = _collect(NOISY, seed=8)
    assert [m.z for m in a] == [m.z for m in b]
    assert [m.z for m in a] != [m.z for m in c]


def test_the_noise_is_each_sensors_generator_drawn_one_value_at_a_time():
    """The suite draws its noise in blocks; the values are those of single draws, in order (past block ends)."""
    spec = SensorSpec(kind="noisy", gnss_sigma=1.0, gnss_velocity_sigma=1.0, heading_sigma=1.0, gnss_rate_hz=10.0)
    _, out = _collect(spec, seconds=30.0, seed=11, x=np.zeros(6))
    streams = np.random.SeedSequence(11).spawn(5)
    gnss, heading = (np.random.Generator(np.random.PCG64(streams[i])) for i in (0, 1))
    for m in out:
        if m.sensor == "gnss":
            assert m.z == tuple(float(gnss.standard_normal()) for _ in range(4))
        elif m.sensor == "heading":
            assert m.z == (float(heading.standard_normal()),)
    assert sum(m.sensor == "heading" for m in out) > 2 * 64  # more than two blocks


def test_zero_noise_measures_the_truth_exactly():
    spec = SensorSpec(kind="noisy", gnss_sigma=0.0, gnss_velocity_sigma=0.0, heading_sigma=0.0, yaw_rate_sigma=0.0,
                      yaw_rate_bias_sigma=0.0, speed_sigma=0.0, speed_bias_sigma=0.0)
    x = np.array([10.0, -5.0, 2.0, 1.0, 0.4, 0.05])
    _, out = _collect(spec, seconds=1.0, x=x)
    along = x[2] * math.cos(x[4]) + x[3] * math.sin(x[4])
    expected = {"gnss": (x[0], x[1], x[2], x[3]), "heading": (x[4],), "gyro": (x[5],), "wheel": (along,)}
    assert all(m.z == expected[m.sensor] for m in out)


def test_a_spec_made_in_code_with_a_negative_nan_or_zero_value_is_refused_by_name():
    for field, value in (("gnss_bias_walk", -0.05), ("gnss_sigma", math.nan), ("gnss_latency", -0.1),
                         ("heading_sigma", math.inf), ("speed_rate_hz", 0.0), ("gnss_rate_hz", math.nan)):
        with pytest.raises(ValueError, match=f"SensorSpec.{field} = "):
            SensorSpec(kind="noisy", **{field: value})
    SensorSpec(kind="noisy", gnss_sigma=0.0, gnss_bias_walk=0.0, gnss_latency=0.0)  # zero noise is a spec
