"""The reference trajectory: constant speed, exact curvature, continuous heading, and derivatives that
match finite differences (also with the speed profile)."""

import math

import numpy as np
import pytest

from taxitest.errors import InputError
from taxitest.reference import Reference, build_reference

# An L-shaped route with a left turn, a right turn, a 120° turn and a straight-through waypoint.
WAYPOINTS = np.array([[0, 0], [100, 0], [100, 80], [140, 80], [180, 80], [130, 150]], dtype=float)
Q = 12.0
V = 3.0


@pytest.fixture
def ref():
    return build_reference(WAYPOINTS, turn_radius=Q, speed=V)


@pytest.fixture
def profiled():
    return build_reference(
        WAYPOINTS, turn_radius=Q, speed=V * 2, max_lateral_accel=0.6, decel=0.5, accel=0.4,
        start_speed=0.0, stop_at_end=True,
    )


def _expected_length(wp, q):
    legs = np.diff(wp, axis=0)
    h = np.arctan2(legs[:, 1], legs[:, 0])
    turn = np.abs(np.mod(np.diff(h) + math.pi, 2 * math.pi) - math.pi)
    return np.hypot(*legs.T).sum() - np.sum(2 * q * np.tan(turn / 2)) + np.sum(q * turn)


def test_length_and_duration_are_those_of_lines_plus_arcs(ref):
    L = _expected_length(WAYPOINTS, Q)
    assert ref.length == pytest.approx(L, rel=1e-12)
    assert ref.duration == pytest.approx(L / V, rel=1e-12)


def test_speed_is_v_ref_at_every_sample(ref):
    smp = ref.samples(0.1)
    assert np.allclose(smp.speed, V, rtol=1e-6, atol=0)
    assert np.allclose(np.linalg.norm(smp.velocity, axis=1), V, rtol=1e-6, atol=0)
    assert smp.t[0] == 0.0 and smp.t[-1] == pytest.approx(ref.duration)
    assert np.allclose(smp.p[0], WAYPOINTS[0]) and np.allclose(smp.p[-1], WAYPOINTS[-1])


def test_consecutive_samples_are_v_dt_apart_on_legs(ref):
    smp = ref.samples(0.1)
    steps = np.linalg.norm(np.diff(smp.p, axis=0), axis=1)
    straight = (smp.curvature[:-1] == 0) & (smp.curvature[1:] == 0)
    assert np.allclose(steps[straight][:-1], V * 0.1, rtol=1e-9)


def test_curvature_is_one_over_q_on_arcs_and_zero_on_legs(ref):
    smp = ref.samples(0.05)
    k = np.abs(smp.curvature)
    on_arc = k > 0
    assert np.allclose(k[on_arc], 1 / Q, rtol=1e-12)
    assert on_arc.any() and (~on_arc).any()
    # Points on arcs are q from a fillet centre; points on legs lie on the waypoint polyline.
    for p, kap in zip(smp.p[~on_arc], smp.curvature[~on_arc]):
        assert kap == 0
        assert _distance_to_polyline(p, WAYPOINTS) < 1e-9


def test_turn_signs_left_positive(ref):
    # First corner (100,0): heading east -> north is a left turn; second (100,80): north -> east is right.
    s1, _ = ref.project([100, 0])
    s2, _ = ref.project([100, 80])
    assert ref.at_length(s1)[2] == pytest.approx(1 / Q)
    assert ref.at_length(s2)[2] == pytest.approx(-1 / Q)


def test_theta_is_continuous_and_unwrapped(ref):
    smp = ref.samples(0.05)
    jumps = np.abs(np.diff(smp.theta))
    assert jumps.max() <= V * 0.05 / Q + 1e-9
    total_turn = smp.theta[-1] - smp.theta[0]
    legs = np.diff(WAYPOINTS, axis=0)
    h = np.arctan2(legs[:, 1], legs[:, 0])
    assert total_turn == pytest.approx(np.sum(np.mod(np.diff(h) + math.pi, 2 * math.pi) - math.pi))


def _finite_difference_check(r, h=1e-4, dt=0.07):
    t = np.arange(h, r.duration - h, dt)
    mid, plus, minus = r.sample(t), r.sample(t + h), r.sample(t - h)
    v_fd = (plus.p - minus.p) / (2 * h)
    a_fd = (plus.velocity - minus.velocity) / (2 * h)
    th_fd = (plus.theta - minus.theta) / (2 * h)
    # Central differences straddling a segment or profile joint are only first-order; skip those.
    smooth = (plus.curvature == minus.curvature) & np.isclose(
        np.linalg.norm(plus.acceleration - minus.acceleration, axis=1), 0, atol=1e-2
    )
    assert smooth.mean() > 0.9
    np.testing.assert_allclose(v_fd, mid.velocity, atol=1e-6)
    np.testing.assert_allclose(a_fd[smooth], mid.acceleration[smooth], atol=1e-5)
    np.testing.assert_allclose(th_fd, mid.curvature * mid.speed, atol=1e-3 * max(1, mid.speed.max()))
    heading = np.stack([np.cos(mid.theta), np.sin(mid.theta)], axis=1)
    moving = mid.speed > 1e-6
    np.testing.assert_allclose(
        mid.velocity[moving] / mid.speed[moving, None], heading[moving], atol=1e-12
    )


def test_finite_differences_match_velocity_and_acceleration(ref):
    _finite_difference_check(ref)
    smp = ref.samples(0.1)
    on_arc = smp.curvature != 0
    assert np.allclose(np.linalg.norm(smp.acceleration[on_arc], axis=1), V**2 / Q)


def test_speed_profile_respects_limits_and_matches_finite_differences(profiled):
    _finite_difference_check(profiled)
    smp = profiled.samples(0.05)
    assert smp.speed[0] == 0.0 and smp.speed[-1] == pytest.approx(0.0, abs=1e-9)
    assert smp.speed.max() == pytest.approx(2 * V, rel=1e-6)
    assert np.all(smp.speed**2 * np.abs(smp.curvature) <= 0.6 + 1e-9)
    tangential = np.einsum("ij,ij->i", smp.acceleration, np.stack([np.cos(smp.theta), np.sin(smp.theta)], 1))
    assert tangential.max() <= 0.4 + 1e-9 and tangential.min() >= -0.5 - 1e-9
    assert profiled.length == pytest.approx(_expected_length(WAYPOINTS, Q))
    s_fd = np.gradient(smp.s, smp.t)
    np.testing.assert_allclose(s_fd[1:-1], smp.speed[1:-1], atol=0.05)


def test_before_start_and_after_end_hold_still(ref):
    before, after = ref.sample(-1.0), ref.sample(ref.duration + 5.0)
    assert np.allclose(before.p, WAYPOINTS[0]) and np.allclose(after.p, WAYPOINTS[-1])
    for s in (before, after):
        assert np.allclose(s.velocity, 0) and np.allclose(s.acceleration, 0) and s.speed == 0
    assert float(after.s) == pytest.approx(ref.length)


def test_project_gives_length_and_signed_cross_track(ref):
    s_true = 30.0
    p, theta, _ = ref.at_length(s_true)
    left = np.array([-math.sin(theta), math.cos(theta)])
    s, d = ref.project(p + 2.5 * left)
    assert s == pytest.approx(s_true) and d == pytest.approx(2.5)
    s_arc = ref.project([100, 0])[0]
    p, theta, kap = ref.at_length(s_arc + 3.0)
    assert kap != 0
    left = np.array([-math.sin(theta), math.cos(theta)])
    s, d = ref.project(p - 1.5 * left)
    assert s == pytest.approx(s_arc + 3.0, abs=1e-9) and d == pytest.approx(-1.5)


def test_collinear_waypoints_make_no_arc():
    r = build_reference(np.array([[0, 0], [10, 0], [25, 0]]), turn_radius=5, speed=2)
    smp = r.samples(0.5)
    assert np.all(smp.curvature == 0) and r.length == pytest.approx(25)


def test_straight_runway_reference():
    r = Reference.straight([0, 0], [0, 300], speed=10)
    smp = r.sample(np.array([0.0, 15.0, 30.0]))
    assert np.allclose(smp.p, [[0, 0], [0, 150], [0, 300]])
    assert np.allclose(smp.theta, math.pi / 2) and r.duration == pytest.approx(30)


def test_overlapping_fillets_name_the_waypoint():
    # 90° turns at waypoints 1 and 2 with q = 12 need 24 m of the 20 m leg between them.
    wp = np.array([[0, 0], [50, 0], [50, 20], [100, 20]])
    with pytest.raises(InputError, match="waypoint 1 and 2"):
        build_reference(wp, turn_radius=12, speed=3)
    assert build_reference(wp, turn_radius=10, speed=3).length > 0  # exactly fits: 10 + 10 = 20


def test_bad_inputs_raise_input_errors():
    with pytest.raises(InputError, match="coincide"):
        build_reference(np.array([[0, 0], [0, 0], [1, 1]]), 5, 3)
    with pytest.raises(InputError, match="U-turn"):
        build_reference(np.array([[0, 0], [10, 0], [0, 0]]), 5, 3)
    with pytest.raises(InputError, match="shape"):
        build_reference(np.array([1.0, 2.0]), 5, 3)
    with pytest.raises(InputError, match="positive"):
        build_reference(WAYPOINTS, 5, 0.0)


def _distance_to_polyline(p, wp):
    best = math.inf
    for a, b in zip(wp[:-1], wp[1:]):
        u = b - a
        t = np.clip((p - a) @ u / (u @ u), 0, 1)
        best = min(best, float(np.linalg.norm(p - (a + t * u))))
    return best


def _s_of_t_by_the_formulas(r, t):
    """Reference._s_of_t as the general formulas on the profile's pieces (no short form), in numpy."""
    tc = np.minimum(np.maximum(t, 0.0), r.duration)
    k = np.searchsorted(r._prof.t0, tc, side="right") - 1
    t0, dt, s0, v0, alpha = (getattr(r._prof, f)[k] for f in ("t0", "dt", "s0", "v0", "alpha"))
    tau = np.minimum(tc - t0, dt)
    v = v0 + alpha * tau
    s = s0 + v0 * tau + 0.5 * alpha * tau**2
    outside = (t < 0.0) | (t > r.duration)
    return (np.minimum(np.maximum(s, 0.0), r.length), np.where(outside, 0.0, np.maximum(v, 0.0)),
            np.where(outside, 0.0, alpha))


@pytest.mark.parametrize("kind", ["constant", "profiled", "two_pieces", "one_ramp"])
def test_path_length_of_time_is_the_general_formulas_bit_for_bit(kind, ref, profiled):
    # The constant-speed short form, one piece and the pieces' gathering give the formulas' floats, signed
    # zeros and NaN.
    leg = WAYPOINTS[:2]
    r = {"constant": ref, "profiled": profiled,
         "two_pieces": build_reference(leg, turn_radius=Q, speed=V, start_speed=0.5),
         "one_ramp": build_reference(leg, turn_radius=Q, speed=V, start_speed=0.0, accel=0.045)}[kind]
    assert (r._constant_speed is not None) == (kind == "constant")
    rng = np.random.default_rng(3)
    d = r.duration
    edges = [-0.0, 0.0, -1.0, d, np.nextafter(d, 0), np.nextafter(d, 2 * d), d + 3.0, np.nan, 1e-300]
    for t in [np.array(edges), rng.uniform(-5.0, d + 5.0, 500), rng.uniform(0, d, (7, 3)), np.float64(d / 3),
              np.array(-0.0), np.array(np.nan), 10.0 + np.arange(11) * 0.01]:
        t = np.asarray(t, dtype=float)
        for got, want in zip(r._s_of_t(t), _s_of_t_by_the_formulas(r, t)):
            assert np.shape(got) == np.shape(want) and type(got) is type(want)
            np.testing.assert_array_equal(got, want)
            assert np.array_equal(np.signbit(got), np.signbit(want))


def _sample_by_the_formulas(r, t):
    """Reference.sample from the segments' fields one by one (no gathered table, no short form of s(t))."""
    t = np.asarray(t, dtype=float)
    s, v, alpha = _s_of_t_by_the_formulas(r, t)
    g = r._seg
    k = np.searchsorted(g.s0, s, side="right") - 1
    arc = g.kappa[k] != 0.0
    ax, ay = (np.where(arc, g.center[k, i], g.start[k, i]) for i in (0, 1))
    b = np.where(arc, 1.0 / np.where(arc, g.kappa[k], 1.0), 0.0)
    c = np.where(arc, 0.0, 1.0)
    sigma = s - g.s0[k]
    theta = g.theta0[k] + g.kappa[k] * sigma
    cos, sin = np.cos(theta), np.sin(theta)
    p = np.stack([ax + b * sin + c * sigma * np.cos(g.theta0[k]), ay - b * cos + c * sigma * np.sin(g.theta0[k])], -1)
    lateral = g.kappa[k] * v**2
    velocity = np.stack([v * cos, v * sin], -1)
    acceleration = np.stack([alpha * cos - lateral * sin, alpha * sin + lateral * cos], -1)
    return p, theta, velocity, acceleration, g.kappa[k], s, v


@pytest.mark.parametrize("kind", ["constant", "profiled"])
def test_sample_is_the_formulas_bit_for_bit(kind, ref, profiled):
    # The gathered table and s(t)'s short form give the formulas' floats and signed zeros.
    r = ref if kind == "constant" else profiled
    rng = np.random.default_rng(5)
    d = r.duration
    for t in [np.array([-1.0, -0.0, 0.0, d, d + 1.0, np.nan]), rng.uniform(-5.0, d + 5.0, 400),
              rng.uniform(0, d, (6, 4)), np.float64(d / 3), 10.0 + np.arange(11) * 0.01]:
        got = r.sample(t)
        want = _sample_by_the_formulas(r, t)
        fields = (got.p, got.theta, got.velocity, got.acceleration, got.curvature, got.s, got.speed)
        for name, a, b in zip(("p", "theta", "velocity", "acceleration", "curvature", "s", "speed"), fields, want):
            assert np.shape(a) == np.shape(b), name
            np.testing.assert_array_equal(a, b, err_msg=name)
            number = ~np.isnan(b)  # a NaN's sign bit is no result
            assert np.array_equal(np.signbit(a)[number], np.signbit(b)[number]), name
        p, theta, kappa = r.at_length(got.s)
        np.testing.assert_array_equal(p, got.p)


def test_project_gives_what_every_segment_gives_along_the_paper_runs():
    # Every kept position of the KLAF paper runs (tests/fixtures/paper_positions.npz), the points halfway between
    # and points beside them, on the runs' own reference: the cells' candidates give the full scan's answer.
    from paper_positions import BASELINE, ROOT
    from test_reference_properties import _project_by_every_segment

    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_parts

    reference = build_parts(load_scenario(ROOT / "scenarios" / "klaf_mpc_none.toml")).reference
    rng = np.random.default_rng(2)
    with np.load(BASELINE) as z:
        runs = [z[n] for n in z.files if n.startswith("klaf_") and "c172p" not in n and not n.endswith("__steps")]
    checked = 0
    for xy in runs:
        points = np.vstack([xy, 0.5 * (xy[1:] + xy[:-1]), xy + rng.normal(scale=0.5, size=xy.shape),
                            xy + rng.normal(scale=6.0, size=xy.shape)])
        for point in points:
            assert reference.project(point) == _project_by_every_segment(reference, point)
            checked += 1
    assert checked > 10000
