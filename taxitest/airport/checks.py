"""The physical checks every airport passes, whether imported from source files or read from GeoJSON.

The importer runs them before it writes a file and the loader runs them after it reads one, so
`airport import` never writes a file that the loader rejects. A failed check is an InputError that
names the file (label), the node, edge or runway, the value and what was expected.
"""

from __future__ import annotations

import math
import re

import numpy as np

from taxitest.errors import InputError

MAX_EXTENT_M = 30_000.0  # every node and runway end lies this close to the reference point [m]
MIN_SEPARATION_M = 0.01  # two nodes closer than this are one place [m]
MAX_WIDTH_M = 200.0  # widest taxiway or runway accepted [m]
MIN_RUNWAY_M = 30.0  # a runway shorter than this is degenerate [m]
MAX_RUNWAY_M = 10_000.0  # [m]
ELEVATION_RANGE_M = (-500.0, 9_000.0)  # airport elevations on Earth [m MSL]
ICAO = re.compile(r"^[A-Za-z0-9_-]{1,16}$")  # it names output files (plots): no path separators


def finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def width_problem(width_m) -> str | None:
    """Why a width [m] is not a physical one (None: unknown is fine)."""
    if width_m is None:
        return None
    if not finite(width_m) or not 0.0 < width_m <= MAX_WIDTH_M:
        return f"width {width_m!r} m; expected 0 < width ≤ {MAX_WIDTH_M:g} m"
    return None


def reference_problem(lat, lon, elevation_m) -> str | None:
    """Why an airport reference point [deg] and elevation [m] cannot be one."""
    if not (finite(lat) and -90.0 <= lat <= 90.0):
        return f"ref_lat {lat!r}; expected a latitude in [-90, 90] degrees"
    if not (finite(lon) and -180.0 <= lon <= 180.0):
        return f"ref_lon {lon!r}; expected a longitude in [-180, 180] degrees"
    low, high = ELEVATION_RANGE_M
    if not (finite(elevation_m) and low <= elevation_m <= high):
        return f"elevation_m {elevation_m!r}; expected {low:g} to {high:g} m"
    return None


def runway_length_problem(length_m: float) -> str | None:
    if not MIN_RUNWAY_M <= length_m <= MAX_RUNWAY_M:
        return f"is {length_m:.1f} m long; expected {MIN_RUNWAY_M:g} to {MAX_RUNWAY_M:g} m between its two ends"
    return None


def colocated_pairs(ids: list[str], xy: dict[str, np.ndarray]) -> list[tuple[str, str, float]]:
    """Pairs of nodes closer than MIN_SEPARATION_M, as (first id, second id, distance [m]), in id order."""
    cell = MIN_SEPARATION_M
    grid: dict[tuple[int, int], list[str]] = {}
    pairs = []
    for i in ids:
        cx, cy = int(math.floor(xy[i][0] / cell)), int(math.floor(xy[i][1] / cell))
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for j in grid.get((cx + dx, cy + dy), ()):
                    d = float(np.linalg.norm(xy[i] - xy[j]))
                    if d < MIN_SEPARATION_M:
                        pairs.append((j, i, d))
        grid.setdefault((cx, cy), []).append(i)
    return pairs


def check_airport(airport, label: str) -> None:
    """Raise an InputError at the first thing that is not a physical airport (see the module docstring)."""

    def fail(what: str):
        raise InputError(f"{label}: {what}")

    if not ICAO.match(airport.icao):
        fail(f"icao {airport.icao!r}; expected an airport code of 1 to 16 letters, digits, '-' or '_'")
    problem = reference_problem(airport.ref_lat, airport.ref_lon, airport.elevation_m)
    if problem:
        fail(problem)
    if not airport.edges:
        fail("no taxiway edges; expected a taxi network")
    for n in airport.nodes.values():
        if not (finite(n.lat) and finite(n.lon) and -90 <= n.lat <= 90 and -180 <= n.lon <= 180):
            fail(f"node {n.id!r}: ({n.lat!r}, {n.lon!r}) is not a latitude/longitude in degrees")
        if n.heading_deg is not None and not (finite(n.heading_deg) and 0.0 <= n.heading_deg <= 360.0):
            fail(f"node {n.id!r}: heading_deg {n.heading_deg!r}; expected a true heading in [0, 360] degrees")
    xy = {i: airport.xy(i) for i in airport.nodes}
    for i, p in xy.items():
        far = float(np.hypot(*p))
        if not far <= MAX_EXTENT_M:
            fail(
                f"node {i!r} is {far / 1000:.1f} km from the airport reference point; expected within "
                f"{MAX_EXTENT_M / 1000:g} km (are the reference point and the nodes of one airport?)"
            )
    for a, b, d in colocated_pairs(list(airport.nodes), xy):
        fail(f"nodes {a!r} and {b!r} are {d * 1000:.1f} mm apart; expected distinct places (at least "
             f"{MIN_SEPARATION_M * 100:g} cm apart): merge them into one node")
    for e in airport.edges:
        where = f"edge {e.a!r}-{e.b!r}"
        for end in (e.a, e.b):
            if end not in airport.nodes:
                fail(f"{where}: {end!r} is not a node id")
        if e.a == e.b:
            fail(f"{where}: joins a node to itself; expected two nodes")
        problem = width_problem(e.width_m)
        if problem:
            fail(f"{where}: {problem}")
    for rw in airport.runways:
        where = f"runway {rw.name!r}"
        problem = width_problem(rw.width_m)
        if problem:
            fail(f"{where}: {problem}")
        idents = [e.ident.strip().upper() for e in rw.ends]
        if not all(idents):
            fail(f"{where}: an end has no ident; expected its designator (e.g. 10, 28L)")
        if idents[0].lstrip("0") == idents[1].lstrip("0"):  # 05 and 5 name one end (Airport.runway_end)
            fail(f"{where}: both ends are called {rw.ends[0].ident!r}; expected two ends (e.g. 10 and 28)")
        if rw.ends[0].node is not None and rw.ends[0].node == rw.ends[1].node:
            fail(f"{where}: both ends are node {rw.ends[0].node!r}; expected a node of its own for each end")
        ends = airport.runway_xy(rw)
        for end, p in zip(rw.ends, ends):
            if not (finite(end.lat) and finite(end.lon) and -90 <= end.lat <= 90 and -180 <= end.lon <= 180):
                fail(f"{where}: end {end.ident!r} ({end.lat!r}, {end.lon!r}) is not a latitude/longitude")
            if not float(np.hypot(*p)) <= MAX_EXTENT_M:
                fail(f"{where}: end {end.ident!r} is more than {MAX_EXTENT_M / 1000:g} km from the reference point")
            if end.heading_deg is not None and not (finite(end.heading_deg) and 0 <= end.heading_deg <= 360):
                fail(f"{where}: end {end.ident!r} heading_deg {end.heading_deg!r}; expected [0, 360] degrees")
            if end.elevation_m is not None and not (
                finite(end.elevation_m) and ELEVATION_RANGE_M[0] <= end.elevation_m <= ELEVATION_RANGE_M[1]
            ):
                fail(f"{where}: end {end.ident!r} elevation_m {end.elevation_m!r}; expected "
                     f"{ELEVATION_RANGE_M[0]:g} to {ELEVATION_RANGE_M[1]:g} m")
            if end.node is not None and end.node not in airport.nodes:
                fail(f"{where}: end {end.ident!r} names node {end.node!r}, which is not a node id")
        length = float(np.linalg.norm(ends[1] - ends[0]))
        problem = runway_length_problem(length)
        if problem:
            fail(f"{where} {problem}")
        for end in rw.ends:
            d = end.displaced_threshold_m
            if not (finite(d) and 0.0 <= d < length):
                fail(f"{where}: end {end.ident!r} displaced_threshold_m {d!r}; expected 0 ≤ d < {length:.0f} m")
