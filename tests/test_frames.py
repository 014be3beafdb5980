"""The local ENU frame: lat/lon round trip and distances against pyproj's geodesic (issue 2 acceptance)."""

import itertools

import numpy as np
import pytest

from taxitest.frames import LocalFrame, geodesic_distance, heading_to_theta, theta_to_heading, wrap_angle

KLAF = (40.412304, -86.936898)
EARTH_M_PER_DEG = 111_000.0  # roughly, to spread test points over a few km


def grid(half_width_m=4000.0, n=9):
    """Lat/lon points on a square grid about the KLAF reference point, ±half_width_m."""
    d = np.linspace(-half_width_m, half_width_m, n) / EARTH_M_PER_DEG
    lat = KLAF[0] + d[:, None] + 0 * d[None, :]
    lon = KLAF[1] + (d[None, :] + 0 * d[:, None]) / np.cos(np.radians(KLAF[0]))
    return lat.ravel(), lon.ravel()


def test_round_trip_within_a_millimetre_across_the_airport():
    frame = LocalFrame(*KLAF, 184.6)
    lat, lon = grid()
    x, y = frame.to_local(lat, lon)
    lat2, lon2 = frame.to_geodetic(x, y)
    north_m = (lat2 - lat) * EARTH_M_PER_DEG
    east_m = (lon2 - lon) * EARTH_M_PER_DEG * np.cos(np.radians(lat))
    assert np.max(np.hypot(north_m, east_m)) < 1e-3
    assert np.max(np.abs(np.hypot(x, y))) > 5000  # the grid reaches the corners of the airport


def test_local_axes_point_east_and_north():
    frame = LocalFrame(*KLAF)
    x, y = frame.to_local(KLAF[0] + 0.01, KLAF[1])
    assert abs(x) < 1e-6 and y == pytest.approx(geodesic_distance(*KLAF, KLAF[0] + 0.01, KLAF[1]), rel=1e-9)
    x, y = frame.to_local(KLAF[0], KLAF[1] + 0.01)
    assert x > 800 and abs(y) < 1.0


def test_local_distances_agree_with_geodesic_within_a_tenth_of_a_percent():
    frame = LocalFrame(*KLAF)
    lat, lon = grid(n=5)
    x, y = frame.to_local(lat, lon)
    worst = 0.0
    for i, j in itertools.combinations(range(len(lat)), 2):
        local = np.hypot(x[i] - x[j], y[i] - y[j])
        true = geodesic_distance(lat[i], lon[i], lat[j], lon[j])
        worst = max(worst, abs(local - true) / true)
    assert worst < 1e-3


def test_heading_and_theta():
    assert heading_to_theta(0.0) == pytest.approx(np.pi / 2)  # north
    assert heading_to_theta(90.0) == pytest.approx(0.0)  # east
    assert theta_to_heading(np.pi) == pytest.approx(270.0)  # west
    for psi in (0.0, 45.0, 179.0, 280.0):
        assert theta_to_heading(heading_to_theta(psi)) == pytest.approx(psi)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-0.5) == pytest.approx(-0.5)
