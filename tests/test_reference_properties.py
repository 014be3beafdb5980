"""Property tests of the reference geometry (lines joined by fillet arcs of radius q) on random routes.

Each route is drawn as leg headings and lengths, so the expected layout is known independently of the
code under test: the fillet at waypoint i turns by Δ_i and is tangent to its legs q tan(|Δ_i|/2) from the
waypoint; the path length is the legs' total less two tangent lengths per fillet plus q|Δ_i| per arc.
"""

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import given, strategies as st

from taxitest.frames import wrap_angle
from taxitest.reference import build_reference

MAX_TURN = 2.8  # [rad] largest heading change drawn (a U-turn, π, has no fillet)


@dataclass(frozen=True)
class Route:
    waypoints: np.ndarray  # (n, 2) [m]
    headings: np.ndarray  # (n − 1,) unwrapped leg headings [rad]
    turns: np.ndarray  # (n − 2,) signed heading change at the inner waypoints [rad]
    q: float  # [m]

    @property
    def tangents(self) -> np.ndarray:
        return self.q * np.tan(np.abs(self.turns) / 2)

    def joints(self):
        """(s, point, heading) where each piece ends: line → arc at T_in, arc → line at T_out."""
        out, s = [], 0.0
        legs = np.hypot(*np.diff(self.waypoints, axis=0).T)
        tangents = np.concatenate([[0.0], self.tangents, [0.0]])
        for i, turn in enumerate(self.turns):
            u_in = np.array([math.cos(self.headings[i]), math.sin(self.headings[i])])
            u_out = np.array([math.cos(self.headings[i + 1]), math.sin(self.headings[i + 1])])
            s += legs[i] - tangents[i] - tangents[i + 1]
            out.append((s, self.waypoints[i + 1] - u_in * tangents[i + 1], self.headings[i]))
            s += self.q * abs(turn)
            out.append((s, self.waypoints[i + 1] + u_out * tangents[i + 1], self.headings[i + 1]))
        return out

    @property
    def length(self) -> float:
        legs = np.hypot(*np.diff(self.waypoints, axis=0).T)
        return float(legs.sum() - 2 * self.tangents.sum() + self.q * np.abs(self.turns).sum())


@st.composite
def routes(draw, max_inner: int = 4, simple: bool = False):
    """A route of 2 to max_inner + 2 waypoints whose fillets fit. simple: every turn the same way and
    less than π in total, so the path never comes back near itself."""
    q = draw(st.floats(2.0, 60.0))
    n_inner = draw(st.integers(0 if not simple else 1, max_inner))
    turn = st.one_of(st.just(0.0), st.floats(-MAX_TURN, MAX_TURN))
    turns = np.array(draw(st.lists(turn, min_size=n_inner, max_size=n_inner)))
    if simple:
        turns = np.abs(turns) * (math.pi - 0.05) / max(math.pi - 0.05, np.abs(turns).sum())
        turns = turns * draw(st.sampled_from([-1.0, 1.0]))
    tangents = np.concatenate([[0.0], q * np.tan(np.abs(turns) / 2), [0.0]])
    extra = st.one_of(st.just(0.0), st.floats(0.5, 300.0))
    legs = [max(tangents[i] + tangents[i + 1] + draw(extra), 0.5) for i in range(n_inner + 1)]
    heading0 = draw(st.floats(-math.pi, math.pi))
    headings = heading0 + np.concatenate([[0.0], np.cumsum(turns)])
    start = np.array([draw(st.floats(-2000.0, 2000.0)), draw(st.floats(-2000.0, 2000.0))])
    steps = np.array(legs)[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])
    waypoints = np.vstack([start, start + np.cumsum(steps, axis=0)])
    return Route(waypoints, headings, turns, q)


speeds = st.floats(0.5, 15.0)


@given(routes(), speeds)
def test_length_is_the_sum_of_lines_and_arcs(route, speed):
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=speed)
    assert math.isclose(ref.length, route.length, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(ref.duration, route.length / speed, rel_tol=1e-9)


@given(routes())
def test_position_and_heading_are_continuous_at_every_joint(route):
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=1.0)
    eps = 1e-7  # [m] either side of a joint
    for s, point, heading in route.joints():
        p, theta, _ = ref.at_length(np.array([s - eps, s + eps]))
        assert np.all(np.hypot(*(p - point).T) <= 2 * eps + 1e-9 * (1 + np.abs(point).max()))
        assert np.all(np.abs(wrap_angle(theta - heading)) <= eps / route.q + 1e-9)
    p, theta, _ = ref.at_length(np.array([0.0, ref.length]))
    np.testing.assert_allclose(p, route.waypoints[[0, -1]], atol=1e-9 * (1 + np.abs(route.waypoints).max()))
    np.testing.assert_allclose(wrap_angle(theta - route.headings[[0, -1]]), 0.0, atol=1e-9)


@given(routes(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_curvature_is_zero_or_plus_minus_one_over_q(route, fractions):
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=1.0)
    _, _, kappa = ref.at_length(np.array(fractions) * ref.length)
    assert np.all((kappa == 0.0) | np.isclose(np.abs(kappa), 1 / route.q, rtol=1e-12))
    joints = route.joints()
    for j, turn in enumerate(route.turns):  # the middle of each fillet turns the way of Δ_i
        (s_in, _, _), (s_out, _, _) = joints[2 * j], joints[2 * j + 1]
        if s_out - s_in > 1e-6:
            assert ref.at_length((s_in + s_out) / 2)[2] == math.copysign(1 / route.q, turn)


@given(routes(), speeds, st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_unit_speed_in_length_and_heading_rate_kappa(route, speed, fractions):
    # ds-steps: the chord between nearby points is the step (lines) or 2 sin(κ h / 2)/κ (arcs)
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=speed)
    h = 1e-3
    s = np.clip(np.array(fractions) * ref.length, 0.0, ref.length - h)
    p0, th0, k0 = ref.at_length(s)
    p1, th1, k1 = ref.at_length(s + h)
    same = k0 == k1
    chord = np.where(k0 == 0, h, 2 * np.sin(np.abs(k0) * h / 2) / np.where(k0 == 0, 1, np.abs(k0)))
    np.testing.assert_allclose(np.hypot(*(p1 - p0).T)[same], chord[same], atol=1e-9 * (1 + np.abs(p0).max()))
    np.testing.assert_allclose((th1 - th0)[same], (k0 * h)[same], atol=1e-12)


def profiles():
    """Optional speed-profile arguments of build_reference: none (constant speed) or some of them."""
    return st.one_of(st.just({}), st.fixed_dictionaries({}, optional={
        "max_lateral_accel": st.floats(0.2, 3.0), "decel": st.floats(0.2, 2.0), "accel": st.floats(0.2, 2.0),
        "start_speed": st.floats(0.0, 1.0), "stop_at_end": st.booleans()}))


@given(routes(max_inner=3), speeds, profiles(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=25))
def test_acceleration_is_s_ddot_t_plus_kappa_s_dot_squared_n_by_finite_differences(route, speed, profile, fractions):
    if "start_speed" in profile:
        profile = dict(profile, start_speed=profile["start_speed"] * speed)
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=speed, **profile)
    h = 1e-4
    t = np.array(fractions) * (ref.duration - 2 * h) + h
    mid, plus, minus = ref.sample(t), ref.sample(t + h), ref.sample(t - h)
    tangent = np.column_stack([np.cos(mid.theta), np.sin(mid.theta)])
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])

    def along(sample):  # s̈: a·T, constant within a profile piece
        return np.sum(sample.acceleration * np.column_stack([np.cos(sample.theta), np.sin(sample.theta)]), axis=1)

    # a central difference over a segment or profile joint is only first order, and the reference stands
    # still outside [0, duration]: keep samples within one piece
    smooth = (plus.curvature == minus.curvature) & (np.abs(along(plus) - along(minus)) < 1e-9)
    smooth &= (minus.t > 0.0) & (plus.t < ref.duration)
    scale = 1 + np.abs(mid.p).max()
    np.testing.assert_allclose(((plus.p - minus.p) / (2 * h))[smooth], mid.velocity[smooth], atol=1e-6 * scale)
    np.testing.assert_allclose(((plus.velocity - minus.velocity) / (2 * h))[smooth], mid.acceleration[smooth],
                               atol=1e-5 * (1 + speed**2))
    np.testing.assert_allclose(((plus.s - minus.s) / (2 * h))[smooth], mid.speed[smooth], atol=1e-6 * (1 + speed))
    # the closed form itself: a_ref = s̈ T + κ ṡ² N
    s_ddot = along(mid)
    expected = s_ddot[:, None] * tangent + (mid.curvature * mid.speed**2)[:, None] * normal
    np.testing.assert_allclose(mid.acceleration, expected, atol=1e-12 * (1 + speed**2))
    assert np.all(mid.speed >= 0) and np.all(mid.speed <= speed * (1 + 1e-12))


@given(routes(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_project_of_a_point_on_the_path_finds_that_point(route, fractions):
    # A path may cross itself: the nearest point found must then be the same point, at zero distance.
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=2.0)
    scale = 1 + np.abs(route.waypoints).max()
    for s in np.array(fractions) * ref.length:
        p, _, _ = ref.at_length(s)
        s_found, cross = ref.project(p)
        assert abs(cross) <= 1e-9 * scale
        assert np.hypot(*(ref.at_length(s_found)[0] - p)) <= 1e-9 * scale


@given(routes(simple=True), speeds, st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_project_of_sample_gives_back_its_path_length(route, speed, fractions):
    # Turning one way by less than π in total, the path never comes back: the nearest point is unique.
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=speed)
    sample = ref.sample(np.array(fractions) * ref.duration)
    for p, s in zip(sample.p, sample.s):
        s_found, cross = ref.project(p)
        assert abs(s_found - s) <= 1e-6 and abs(cross) <= 1e-6


@given(routes())
def test_heading_is_the_unwrapped_leg_heading_at_the_ends_and_never_jumps(route):
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=1.0)
    s = np.linspace(0.0, ref.length, 400)
    _, theta, _ = ref.at_length(s)
    assert np.all(np.abs(np.diff(theta)) <= (s[1] - s[0]) / route.q + 1e-9)
    assert abs(theta[-1] - theta[0] - route.turns.sum()) <= 1e-9  # unwrapped: no 2π jumps


def _project_by_every_segment(ref, point):
    """Reference.project's definition: every segment in order, a later one when nearer by more than 1e-12 m."""
    best = (math.inf, 0.0, 0.0)
    for g in ref._py_segments:
        found = ref._py_foot(g, float(point[0]), float(point[1]))
        if found[0] < best[0] - 1e-12:
            best = found
    return best[1], best[2]


@given(routes(), st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(-40.0, 40.0), st.integers(0, 3)),
                          min_size=1, max_size=20))
def test_project_scans_only_a_cells_candidates_and_gives_what_every_segment_gives(route, draws):
    # Points beside the path, at its joints (where a line's and an arc's feet tie), at grid-cell corners and far off.
    ref = build_reference(route.waypoints, turn_radius=route.q, speed=2.0)
    joints = [p for _, p, _ in route.joints()] or [route.waypoints[0]]
    for fraction, offset, kind in draws:
        p, theta, _ = ref.at_length(fraction * ref.length)
        if kind == 1:
            p = joints[int(fraction * (len(joints) - 1))] + offset * 1e-3
        elif kind == 2:
            p = 8.0 * np.round(p / 8.0) + [0.0, offset * 1e-9]
        elif kind == 3:
            p = p + offset * 100.0
        point = p + offset * np.array([-math.sin(theta), math.cos(theta)]) if kind == 0 else p
        assert ref.project(point) == _project_by_every_segment(ref, point)
