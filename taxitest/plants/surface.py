"""The runway surface under each wheel of a JSBSim aircraft: dry, wet, icy, or a free friction factor.

JSBSim's tyre model takes a static, a dynamic and a side friction coefficient per gear unit
(gear/unit[i]/static_friction_coeff, dynamic_friction_coeff, side_friction_coeff; writable, checked on
the c172p and the 737). A surface scales all three of a wheel by its friction factor; the rolling
resistance is scaled for the whole aircraft through ground/rolling_friction-factor. (JSBSim's own
ground/static-friction-factor acts on every wheel at once, and its per-unit static-friction-factor is
overwritten each frame, so per-wheel coefficients are what lets one wheel stand on ice while the others
do not.)

Friction factors of the named conditions, relative to JSBSim's dry coefficients (c172p: static 0.8,
dynamic 0.5): wet 0.5, icy 0.1. They follow the usual tyre-runway values: dry 0.7-0.8, wet 0.4
(FAA/ICAO "good"-"medium" braking action), ice 0.05-0.1 ("poor"-"nil"). They are modelling choices;
what they do to each aircraft (braking deceleration, side grip) is measured, see the README.

Regions: a disc (centre, radius) or a polygon in local metres (or lat/lon, converted at build) with a
condition or factor of its own; a wheel inside several takes the first. Regions are checked every plant
step at each wheel's position (main-gear midpoint + the wheel's offset along and across the heading).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from taxitest.units import INCH

CONDITIONS = {"dry": 1.0, "wet": 0.5, "icy": 0.1}
COEFFICIENTS = ("static_friction_coeff", "dynamic_friction_coeff", "side_friction_coeff")


@dataclass(frozen=True)
class SurfaceRegion:
    """A patch of the airport with its own friction factor. Shape: disc (center, radius) or polygon."""

    name: str
    factor: float
    center: tuple[float, float] | None = None  # [m] local ENU
    radius: float = 0.0  # [m]
    polygon: tuple[tuple[float, float], ...] = ()  # [m] local ENU vertices
    geodetic: bool = False  # center / polygon are (lat, lon) [deg] until in_frame converts them

    def in_frame(self, frame) -> "SurfaceRegion":
        """The region in local metres of frame (a LocalFrame)."""
        if not self.geodetic:
            return self
        def local(p):
            x, y = frame.to_local(p[0], p[1])
            return (float(x), float(y))
        if self.center is not None:
            return dataclasses.replace(self, center=local(self.center), geodetic=False)
        return dataclasses.replace(self, polygon=tuple(local(p) for p in self.polygon), geodetic=False)

    @functools.cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) [m]: a point outside them is outside the region."""
        if self.center is not None:
            cx, cy = self.center
            return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius
        xs, ys = [p[0] for p in self.polygon], [p[1] for p in self.polygon]
        return min(xs), min(ys), max(xs), max(ys)

    def contains(self, x: float, y: float) -> bool:
        """Whether the point (x, y) [m] lies in the region (its boundary included for a disc)."""
        x_min, y_min, x_max, y_max = self.bounds
        if not (x_min <= x <= x_max and y_min <= y <= y_max):
            return False
        if self.center is not None:
            return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius
        inside = False
        pts = self.polygon
        j = len(pts) - 1
        for i in range(len(pts)):  # even-odd rule
            xi, yi = pts[i]
            xj, yj = pts[j]
            if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
                inside = not inside
            j = i
        return inside


@dataclass(frozen=True)
class SurfaceSpec:
    """The scenario's [surface] table, regions already in local metres."""

    condition: str = "dry"
    friction_factor: float | None = None  # overrides the condition's factor
    rolling_factor: float = 1.0  # ground/rolling_friction-factor
    regions: tuple[SurfaceRegion, ...] = ()

    def in_frame(self, frame) -> "SurfaceSpec":
        return dataclasses.replace(self, regions=tuple(r.in_frame(frame) for r in self.regions))

    @property
    def factor(self) -> float:
        return CONDITIONS[self.condition] if self.friction_factor is None else self.friction_factor

    @property
    def is_dry_default(self) -> bool:
        return self.factor == 1.0 and self.rolling_factor == 1.0 and not self.regions


class SurfaceApplier:
    """Writes each wheel's friction coefficients for the surface it stands on."""

    def __init__(self, spec: SurfaceSpec):
        self.spec = spec
        self._setters: list[list] = []
        self._dry: list[tuple[float, ...]] = []
        self._offsets: list[tuple[float, float]] = []  # (forward, left) of each wheel from the main-gear midpoint [m]
        self._factors: list[float | None] = []

    def attach(self, fdm, gear_count: int, x: float, y: float, theta: float) -> None:
        """Read the dry coefficients and wheel positions of the loaded aircraft; apply the surface under the
        wheels with the main-gear midpoint at (x, y) [m] heading θ [rad] (the start pose)."""
        pm = fdm.get_property_manager()
        xs = [fdm[f"gear/unit[{i}]/x-position"] for i in range(gear_count)]
        ys = [fdm[f"gear/unit[{i}]/y-position"] for i in range(gear_count)]
        mains = sorted(range(gear_count), key=lambda i: xs[i])[-2:]
        mid_x = sum(xs[i] for i in mains) / len(mains)
        mid_y = sum(ys[i] for i in mains) / len(mains)
        self._setters, self._dry, self._offsets, self._factors = [], [], [], []
        for i in range(gear_count):
            nodes = [pm.get_node(f"gear/unit[{i}]/{name}") for name in COEFFICIENTS]
            self._setters.append([n.set_double_value for n in nodes])
            self._dry.append(tuple(n.get_double_value() for n in nodes))
            # structural frame: x aft, y right [in]
            self._offsets.append((-(xs[i] - mid_x) * INCH, -(ys[i] - mid_y) * INCH))
            self._factors.append(None)
        fdm["ground/rolling_friction-factor"] = self.spec.rolling_factor
        for i in range(gear_count):
            self._set(i, self.spec.factor)
        self.update(x, y, theta)

    def _set(self, i: int, factor: float) -> None:
        if self._factors[i] == factor:
            return
        self._factors[i] = factor
        for setter, dry in zip(self._setters[i], self._dry[i]):
            setter(dry * factor)

    def update(self, x: float, y: float, theta: float) -> None:
        """Wheels at the main-gear midpoint (x, y) [m] heading θ [rad]: each takes its region's factor."""
        if not self.spec.regions:
            return
        c, s = math.cos(theta), math.sin(theta)
        base = self.spec.factor
        for i, (fwd, left) in enumerate(self._offsets):
            wx, wy = x + fwd * c - left * s, y + fwd * s + left * c
            factor = base
            for region in self.spec.regions:
                if region.contains(wx, wy):
                    factor = region.factor
                    break
            self._set(i, factor)

    @property
    def wheel_factors(self) -> list[float]:
        return [f if f is not None else math.nan for f in self._factors]


def region_polygon_area(points: np.ndarray) -> float:
    """Shoelace area [m²] of a polygon (n, 2); zero means degenerate."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
