"""The scenario's [sensors], [actuation], [surface] and [loading] tables: strict reading and their resolved form.

Every number is finite and range-checked (one line naming the file and the dotted key). Degrees appear
in the file where the key says so (`_deg`, `_deg_s`); the specs hold SI. A rate limit of 0 means none.
With [sensors] type = "perfect" (the default) no other sensor key may be given: a noise level that would
silently not apply must not make a run look like it was tested with it.
"""

from __future__ import annotations

import math

import numpy as np

from taxitest.actuation import ActuationSpec
from taxitest.plants.loading import LoadingSpec
from taxitest.plants.surface import CONDITIONS, SurfaceRegion, SurfaceSpec, region_polygon_area
from taxitest.sensors import SensorSpec
from taxitest.toml_input import Table, check_number

SENSOR_TYPES = ("perfect", "noisy")
ESTIMATORS = ("ekf", "none")
MAX_RATE_HZ = 2000.0
MAX_REGIONS = 50  # surface regions (each is tested at each wheel, each plant step)
MAX_VERTICES = 200  # of one region's polygon
MAX_REGION_NAME_CHARS = 200


def _num(t: Table, name: str, default, low: float, high: float):
    value = t.take(name, float, default, low=low, high=high)
    if value is not None and not math.isfinite(value):
        t.fail(name, f"{value!r} is not a finite number; expected {low} to {high}")
    return value


def _rate(t: Table, name: str, default: float) -> float:
    return _num(t, name, default, 0.01, MAX_RATE_HZ)


def parse_sensors(t: Table) -> SensorSpec:
    kind = t.take("type", str, "perfect", choices=SENSOR_TYPES)
    given = [name for name in SENSOR_KEYS if t.has(name)]
    d = SensorSpec()
    spec = SensorSpec(
        kind="noisy",
        estimator=t.take("estimator", str, d.estimator, choices=ESTIMATORS),
        gnss_sigma=_num(t, "gnss_sigma_m", d.gnss_sigma, 0.0, 100.0),
        gnss_bias_walk=_num(t, "gnss_bias_walk_m_per_sqrt_s", d.gnss_bias_walk, 0.0, 10.0),
        gnss_rate_hz=_rate(t, "gnss_rate_hz", d.gnss_rate_hz),
        gnss_latency=_num(t, "gnss_latency_s", d.gnss_latency, 0.0, 5.0),
        gnss_velocity=t.take("gnss_velocity", bool, d.gnss_velocity),
        gnss_velocity_sigma=_num(t, "gnss_velocity_sigma_m_s", d.gnss_velocity_sigma, 0.0, 50.0),
        heading_sigma=math.radians(_num(t, "heading_sigma_deg", math.degrees(d.heading_sigma), 0.0, 90.0)),
        heading_rate_hz=_rate(t, "heading_rate_hz", d.heading_rate_hz),
        yaw_rate_sigma=math.radians(_num(t, "yaw_rate_sigma_deg_s", math.degrees(d.yaw_rate_sigma), 0.0, 90.0)),
        yaw_rate_bias_sigma=math.radians(
            _num(t, "yaw_rate_bias_deg_s", math.degrees(d.yaw_rate_bias_sigma), 0.0, 90.0)
        ),
        yaw_rate_rate_hz=_rate(t, "yaw_rate_rate_hz", d.yaw_rate_rate_hz),
        speed_sigma=_num(t, "speed_sigma_m_s", d.speed_sigma, 0.0, 50.0),
        speed_bias_sigma=_num(t, "speed_bias_m_s", d.speed_bias_sigma, 0.0, 50.0),
        speed_rate_hz=_rate(t, "speed_rate_hz", d.speed_rate_hz),
        accel_noise=_num(t, "ekf_accel_noise", d.accel_noise, 1e-6, 100.0),
        yaw_accel_noise=_num(t, "ekf_yaw_accel_noise", d.yaw_accel_noise, 1e-6, 100.0),
    )
    t.finish()
    if kind == "perfect":
        if given:  # a noise level that would silently not apply
            t.fail(given[0], 'sensors.type is "perfect", so this key would not apply; expected type = "noisy" with it')
        return SensorSpec()
    return spec


def sensors_resolved(s: SensorSpec) -> dict:
    if s.perfect:
        return {"type": "perfect"}
    return {
        "type": s.kind,
        "estimator": s.estimator,
        "gnss_sigma_m": s.gnss_sigma,
        "gnss_bias_walk_m_per_sqrt_s": s.gnss_bias_walk,
        "gnss_rate_hz": s.gnss_rate_hz,
        "gnss_latency_s": s.gnss_latency,
        "gnss_velocity": s.gnss_velocity,
        "gnss_velocity_sigma_m_s": s.gnss_velocity_sigma,
        "heading_sigma_deg": math.degrees(s.heading_sigma),
        "heading_rate_hz": s.heading_rate_hz,
        "yaw_rate_sigma_deg_s": math.degrees(s.yaw_rate_sigma),
        "yaw_rate_bias_deg_s": math.degrees(s.yaw_rate_bias_sigma),
        "yaw_rate_rate_hz": s.yaw_rate_rate_hz,
        "speed_sigma_m_s": s.speed_sigma,
        "speed_bias_m_s": s.speed_bias_sigma,
        "speed_rate_hz": s.speed_rate_hz,
        "ekf_accel_noise": s.accel_noise,
        "ekf_yaw_accel_noise": s.yaw_accel_noise,
    }


SENSOR_KEYS = tuple(k for k in sensors_resolved(SensorSpec(kind="noisy")) if k != "type")


def _limit(t: Table, name: str, high: float) -> float:
    value = _num(t, name, 0.0, 0.0, high)
    return math.inf if value == 0.0 else value


def parse_actuation(t: Table) -> ActuationSpec:
    spec = ActuationSpec(
        delay_s=_num(t, "delay_s", 0.0, 0.0, 5.0),
        throttle_rate=_limit(t, "throttle_rate", 1000.0),
        brake_rate=_limit(t, "brake_rate", 1000.0),
        steer_rate_deg_s=_limit(t, "steer_rate_deg_s", 10000.0),
        force_rate=_limit(t, "force_rate", 1e9),
        torque_rate=_limit(t, "torque_rate", 1e9),
    )
    t.finish()
    return spec


def actuation_resolved(a: ActuationSpec) -> dict:
    def zero_if_inf(v):
        return 0.0 if math.isinf(v) else v

    return {
        "delay_s": a.delay_s, "throttle_rate": zero_if_inf(a.throttle_rate), "brake_rate": zero_if_inf(a.brake_rate),
        "steer_rate_deg_s": zero_if_inf(a.steer_rate_deg_s), "force_rate": zero_if_inf(a.force_rate),
        "torque_rate": zero_if_inf(a.torque_rate),
    }


def _points(t: Table, name: str, latlon: bool, extent_m: float):
    """A list of [a, b] pairs, each number checked where it stands (key name[i][j]): [lat, lon] in degrees, or
    [x, y] local metres within extent_m of the airport's reference point."""
    value = t.take(name, list, None)
    if value is None:
        return None
    if not value:
        t.fail(name, "is empty; expected a list of [a, b] pairs")
    if len(value) > MAX_VERTICES:
        t.fail(name, f"{len(value)} vertices are too many; expected at most {MAX_VERTICES}")
    pair = "[lat, lon] in degrees" if latlon else "[x, y] in local metres"
    bounds = ((-90.0, 90.0), (-180.0, 180.0)) if latlon else ((-extent_m, extent_m),) * 2
    points = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            t.fail(f"{name}[{i}]", f"expected a pair {pair}, got {p!r:.60}")
        points.append(tuple(
            check_number(c, lambda m, i=i, j=j: t.fail(f"{name}[{i}][{j}]", m), low=low, high=high)
            for j, (c, (low, high)) in enumerate(zip(p, bounds))
        ))
    return tuple(points)


def _factor(t: Table):
    """(condition, factor): at most one of condition / friction_factor (None for the one not given)."""
    condition = t.take("condition", str, None, choices=tuple(CONDITIONS))
    factor = _num(t, "friction_factor", None, 0.01, 2.0)
    if condition is not None and factor is not None:
        t.fail("friction_factor", "give either condition or friction_factor, not both")
    return condition, factor


def parse_surface(t: Table, extent_m: float) -> SurfaceSpec:
    """Regions given in lat/lon keep them (geodetic=True) until the build converts them with the airport's frame
    (and checks that they lie within extent_m [m] of it); local ones must lie within extent_m here."""
    condition, factor = _factor(t)
    rolling = _num(t, "rolling_factor", 1.0, 0.1, 10.0)
    regions = []
    items = t.take("regions", list, [])
    if len(items) > MAX_REGIONS:  # every region is looked at for every wheel at every plant step
        t.fail("regions", f"{len(items)} regions are too many; expected at most {MAX_REGIONS}")
    for i, item in enumerate(items):
        r = Table(item, t.source, f"{t.key('regions')}[{i}]")
        name = r.take("name", str, f"region{i + 1}", max_chars=MAX_REGION_NAME_CHARS)
        rc, rf = _factor(r)
        if rc is None and rf is None:
            r.fail("condition", "a region needs its own condition or friction_factor")
        region_factor = CONDITIONS[rc] if rf is None else rf
        center = _points(r, "center", False, extent_m)
        center_ll = _points(r, "center_latlon", True, extent_m)
        polygon = _points(r, "polygon", False, extent_m)
        polygon_ll = _points(r, "polygon_latlon", True, extent_m)
        shapes = [k for k, v in (("center", center), ("center_latlon", center_ll), ("polygon", polygon),
                                 ("polygon_latlon", polygon_ll)) if v is not None]
        if len(shapes) != 1:
            r.fail(
                "center",
                f"give exactly one of center, center_latlon (a disc, with radius_m), polygon, polygon_latlon; "
                f"got {', '.join(shapes) or 'none'}",
            )
        radius = _num(r, "radius_m", None, 0.01, 1e4)
        disc = center or center_ll
        if disc is not None:
            if len(disc) != 1:
                r.fail(shapes[0], "a disc has one centre: [x, y] (or [lat, lon]) inside a list, e.g. [[120.0, -40.0]]")
            if radius is None:
                r.fail("radius_m", "a disc needs radius_m; expected a radius in metres")
            regions.append(SurfaceRegion(name, region_factor, center=disc[0], radius=radius, geodetic=center is None))
        else:
            if radius is not None:
                r.fail("radius_m", "radius_m applies to a disc (center), not to a polygon")
            pts = polygon or polygon_ll
            if len(pts) < 3:
                r.fail(shapes[0], f"a polygon needs at least three vertices, got {len(pts)}")
            if region_polygon_area(np.array(pts)) <= 0.0:
                r.fail(shapes[0], "the polygon has no area; expected vertices that enclose a patch")
            regions.append(SurfaceRegion(name, region_factor, polygon=pts, geodetic=polygon is None))
        r.finish()
    t.finish()
    return SurfaceSpec(
        condition=condition or "dry", friction_factor=factor, rolling_factor=rolling, regions=tuple(regions)
    )


def surface_resolved(s: SurfaceSpec) -> dict:
    out = {"condition": s.condition, "friction_factor": s.friction_factor, "rolling_factor": s.rolling_factor}
    if s.friction_factor is not None:
        out.pop("condition")
    regions = []
    for r in s.regions:
        item = {"name": r.name, "friction_factor": r.factor}
        suffix = "_latlon" if r.geodetic else ""
        if r.center is not None:
            item.update({"center" + suffix: [list(r.center)], "radius_m": r.radius})
        else:
            item["polygon" + suffix] = [list(p) for p in r.polygon]
        regions.append(item)
    out["regions"] = regions
    return out


def parse_loading(t: Table) -> LoadingSpec:
    spec = LoadingSpec(
        payload_kg=_num(t, "payload_kg", 0.0, 0.0, 1e6),
        payload_forward_m=_num(t, "payload_forward_m", 0.0, -100.0, 100.0),
        payload_right_m=_num(t, "payload_right_m", 0.0, -50.0, 50.0),
        fuel_fraction=_num(t, "fuel_fraction", None, 0.0, 1.0),
    )
    if spec.payload_kg == 0.0 and (spec.payload_forward_m or spec.payload_right_m):
        t.fail("payload_forward_m" if spec.payload_forward_m else "payload_right_m",
               "a payload position needs a payload_kg > 0")
    t.finish()
    return spec


def loading_resolved(s: LoadingSpec) -> dict:
    return {"payload_kg": s.payload_kg, "payload_forward_m": s.payload_forward_m, "payload_right_m": s.payload_right_m,
            "fuel_fraction": s.fuel_fraction}
