"""Local East-North-Up frame about an airport reference point, and angle conventions.

Inside the package everything is SI in the local frame: x east [m], y north [m], θ the math angle
counter-clockwise from east [rad]. Aviation true heading ψ is clockwise from north [deg]:
θ = π/2 − ψ. Lat/lon and headings in degrees appear only at the edges (files, JSBSim, MAVLink).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, cached_property

import numpy as np


@dataclass(frozen=True)
class LocalFrame:
    """Azimuthal equidistant projection about (lat0, lon0) [deg]; alt0 is the reference altitude [m MSL].

    The pyproj projection is made at the first conversion: a run whose airport positions and route come from
    their caches (taxitest.airport.positions, taxitest.routing.route_cache) converts nothing and never imports
    pyproj."""

    lat0: float
    lon0: float
    alt0: float = 0.0

    @cached_property
    def _proj(self):
        from pyproj import Proj

        return Proj(proj="aeqd", lat_0=self.lat0, lon_0=self.lon0, ellps="WGS84", units="m")

    def to_local(self, lat, lon):
        """Geodetic lat/lon [deg] -> local (x east, y north) [m]; scalars or arrays."""
        x, y = self._proj(lon, lat)
        return x, y

    def to_local_point(self, lat: float, lon: float) -> tuple[float, float]:
        """to_local for one point of plain floats: the same projection without Proj.__call__'s
        argument handling (a plant converts its position every step)."""
        return self._proj.transform(lon, lat)

    def to_geodetic(self, x, y):
        """Local (x, y) [m] -> (lat, lon) [deg]; scalars or arrays."""
        lon, lat = self._proj(x, y, inverse=True)
        return lat, lon


def geodesic_distance(lat1, lon1, lat2, lon2) -> float:
    """Distance on the WGS84 ellipsoid [m] between two lat/lon points [deg]."""
    _, _, dist = _wgs84().inv(lon1, lat1, lon2, lat2)
    return float(dist)


@cache
def _wgs84():
    """The WGS84 ellipsoid's pyproj Geod, made once when first asked for."""
    from pyproj import Geod

    return Geod(ellps="WGS84")


def yaw_to_theta(psi):
    """Heading ψ [rad, clockwise from north] -> math angle θ = π/2 − ψ [rad, counter-clockwise from east]."""
    return math.pi / 2 - psi


def theta_to_yaw(theta: float) -> float:
    """Math angle θ [rad] -> heading ψ = π/2 − θ [rad] wrapped to (−π, π] (MAVLink's yaw)."""
    return math.atan2(math.cos(theta), math.sin(theta))


def heading_to_theta(psi_deg):
    """True heading ψ [deg, clockwise from north] -> math angle θ [rad, counter-clockwise from east];
    a plain float in, a plain float out (a plant converts its heading every step)."""
    if isinstance(psi_deg, (float, int)):
        return yaw_to_theta(math.radians(psi_deg))
    return yaw_to_theta(np.radians(psi_deg))


def theta_to_heading(theta):
    """Math angle θ [rad] -> true heading ψ [deg] in [0, 360)."""
    psi = np.mod(90.0 - np.degrees(theta), 360.0)
    return psi - 360.0 * (psi >= 360.0)  # np.mod rounds a tiny negative up to 360.0


def wrap_angle(a):
    """Wrap an angle [rad] to (−π, π]; a plain float in, a plain float out, arrays elementwise."""
    if isinstance(a, float):
        w = (a + math.pi) % (2 * math.pi) - math.pi  # the same floats as np.mod below, without numpy's cost
        return math.pi if w == -math.pi else w
    w = np.mod(np.asarray(a) + math.pi, 2 * math.pi) - math.pi
    w = np.where(w == -math.pi, math.pi, w)
    return float(w) if np.ndim(w) == 0 else w


def unwrap_near(a, near):
    """The angle a + 2πk [rad] nearest to near [rad]: a heading kept continuous across ±π."""
    return near + wrap_angle(a - near)
