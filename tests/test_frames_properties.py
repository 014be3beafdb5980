"""Property tests of the frames: lat/lon ⇄ local ENU round trips across an airport's extent anywhere on
Earth, the azimuthal-equidistant known answers (distance and bearing from the reference point are the
geodesic's), heading/θ conversions (degrees and MAVLink's radians), the range of wrap_angle and unwrap_near."""

import math

import numpy as np
from hypothesis import example, given, strategies as st
from pyproj import Geod

from taxitest.frames import (
    LocalFrame,
    geodesic_distance,
    heading_to_theta,
    theta_to_heading,
    theta_to_yaw,
    unwrap_near,
    wrap_angle,
    yaw_to_theta,
)

WGS84 = Geod(ellps="WGS84")
EXTENT = 10_000.0  # [m] half-width drawn about the reference point (the largest airports span ~ 8 km)

reference_points = st.tuples(st.floats(-85.0, 85.0), st.floats(-180.0, 180.0))
offsets = st.tuples(st.floats(-EXTENT, EXTENT), st.floats(-EXTENT, EXTENT))
angles = st.floats(-1e4, 1e4)


def geodetic_near(ref, offset):
    """The point offset (east, north) [m] from ref along the geodesic's bearing: lat, lon [deg]."""
    east, north = offset
    azimuth = math.degrees(math.atan2(east, north))
    lon, lat, _ = WGS84.fwd(ref[1], ref[0], azimuth, math.hypot(east, north))
    return lat, lon


@given(reference_points, st.lists(offsets, min_size=1, max_size=8))
def test_geodetic_to_local_and_back_within_a_millimetre(ref, points):
    frame = LocalFrame(*ref)
    lat, lon = np.array([geodetic_near(ref, p) for p in points]).T
    x, y = frame.to_local(lat, lon)
    lat2, lon2 = frame.to_geodetic(x, y)
    for a, b, c, d in zip(lat, lon, lat2, lon2):
        assert geodesic_distance(a, b, c, d) < 1e-3


@given(reference_points, st.lists(offsets, min_size=1, max_size=8))
def test_local_to_geodetic_and_back_within_a_millimetre(ref, points):
    frame = LocalFrame(*ref)
    x, y = np.array(points).T
    lat, lon = frame.to_geodetic(x, y)
    x2, y2 = frame.to_local(lat, lon)
    assert np.max(np.hypot(x2 - x, y2 - y)) < 1e-3


@given(reference_points, offsets)
def test_distance_and_bearing_from_the_reference_point_are_the_geodesics(ref, offset):
    # azimuthal equidistant: range and azimuth from the centre are exact
    frame = LocalFrame(*ref)
    lat, lon = geodetic_near(ref, offset)
    x, y = frame.to_local_point(lat, lon)
    assert np.allclose((x, y), frame.to_local(lat, lon), rtol=0, atol=1e-9)
    assert abs(math.hypot(x, y) - math.hypot(*offset)) < 1e-3
    if math.hypot(*offset) > 1.0:
        bearing = math.degrees(math.atan2(offset[0], offset[1]))
        assert abs(wrap_angle(heading_to_theta(bearing) - math.atan2(y, x))) < 1e-6


@given(angles)
def test_heading_to_theta_and_back(psi):
    back = theta_to_heading(heading_to_theta(psi))
    assert 0.0 <= back < 360.0
    assert abs(wrap_angle(math.radians(back - psi))) < 1e-9


@given(angles)
@example(float(np.nextafter(math.pi / 2, 4.0)))  # 90° − degrees(θ) = −1e-14, which np.mod rounds to 360
def test_theta_to_heading_and_back(theta):
    psi = theta_to_heading(theta)
    assert 0.0 <= psi < 360.0
    assert abs(wrap_angle(heading_to_theta(psi) - theta)) < 1e-9


@given(st.floats(0.0, 360.0, exclude_max=True))
def test_headings_turn_clockwise_and_theta_counter_clockwise(psi):
    # a small turn to the right (ψ up) is a small negative turn in θ
    assert abs(wrap_angle(heading_to_theta(psi + 1e-3) - heading_to_theta(psi)) + math.radians(1e-3)) < 1e-12


@given(angles)
@example(math.pi)
@example(-math.pi)
@example(float(np.nextafter(-math.pi, -4.0)))
@example(3 * math.pi)
def test_wrap_angle_is_in_minus_pi_to_pi_and_the_same_direction(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert abs(math.cos(w) - math.cos(a)) < 1e-9 and abs(math.sin(w) - math.sin(a)) < 1e-9
    assert wrap_angle(w) == w


@given(st.lists(angles, min_size=1, max_size=20))
def test_wrap_angle_on_arrays_is_elementwise(values):
    wrapped = wrap_angle(np.array(values))
    assert wrapped.shape == (len(values),)
    assert np.all((wrapped > -math.pi) & (wrapped <= math.pi))
    assert list(wrapped) == [wrap_angle(v) for v in values]


def test_yaw_known_answers():
    assert yaw_to_theta(0.0) == math.pi / 2  # north
    assert yaw_to_theta(math.pi / 2) == 0.0  # east
    assert theta_to_yaw(0.0) == math.pi / 2 and theta_to_yaw(math.pi) == -math.pi / 2  # east, west
    assert theta_to_yaw(-math.pi / 2) == math.pi  # south: the (−π, π] end


@given(angles)
def test_theta_to_yaw_and_back(theta):
    psi = theta_to_yaw(theta)
    assert -math.pi < psi <= math.pi
    assert abs(wrap_angle(yaw_to_theta(psi) - theta)) < 1e-9
    assert abs(wrap_angle(math.radians(theta_to_heading(theta)) - psi)) < 1e-9  # degrees and radians agree


@given(st.lists(st.floats(-720.0, 720.0), min_size=1, max_size=10))
def test_heading_to_theta_of_a_float_is_a_float_and_the_same_as_on_arrays(psis):
    one = [heading_to_theta(p) for p in psis]
    assert all(type(t) is float for t in one)
    assert one == heading_to_theta(np.array(psis)).tolist()


@given(angles, angles)
def test_unwrap_near_is_the_same_angle_nearest_near(a, near):
    u = unwrap_near(a, near)
    assert abs(u - near) <= math.pi + 1e-9
    assert abs(math.remainder(u - a, 2 * math.pi)) < 1e-9
