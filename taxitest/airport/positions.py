"""The local positions of an airport file's nodes and runway ends, kept on disk, so that loading an unchanged
file checks it on positions projected before, without importing pyproj (about 0.07 s of a run's start).

The projection (taxitest.frames.LocalFrame, pyproj) stays the definition of a position; the cache only stores
what it returned. One JSON file per airport file content in <cache root>/airports (the root: see
taxitest.disk_cache), named by its key: a SHA-256 of the file's bytes, the source text of taxitest/airport/,
taxitest/frames.py and this module, and the versions of numpy and pyproj. Floats are written as Python's repr,
which reads back as the same float (tests/airport/test_positions.py). Every check of the loader runs as
before, on those positions. A file is written atomically after the airport passed its checks and holds its
key and a digest of its positions; one whose key, digest or layout does not match (stale, truncated,
corrupt), whose nodes are not the airport's, or whose positions are not within PLAUSIBLE_M of an estimate
without pyproj (near_projection: a hand edit with its digest made again), is projected again and replaced,
never used. A cache folder
that cannot be read or written only costs the projection.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from taxitest.airport.geojson_file import WHAT, airport_from_bytes
from taxitest.airport.model import Airport
from taxitest.airport.parts import read_source_bytes
from taxitest.disk_cache import cache_root, digest_of, read_cache_file, remove_stale_temporaries, write_atomic

POSITIONS_FORMAT = 1  # the file layout below; part of every key
PACKAGES = ("numpy", "pyproj")
PLAUSIBLE_M = 1.0  # [m] a position read back farther than this from spherical_aeqd's estimate is not used
_A, _E2 = 6378137.0, (1 / 298.257223563) * (2 - 1 / 298.257223563)  # WGS84 semi-major axis [m], e²
_PACKAGE = Path(__file__).resolve().parents[1]  # taxitest/


def sources() -> tuple[Path, ...]:
    """The modules that read an airport file and project it: taxitest/airport/ whole and taxitest/frames.py."""
    return tuple(sorted((_PACKAGE / "airport").glob("*.py"))) + (_PACKAGE / "frames.py",)


def read_geojson_cached(path: str | Path, folder: Path | None = None) -> tuple[Airport, str]:
    """(read_geojson(path), where its positions came from: "cache", "projected" or "projected, not cached
    (why)"). InputError as read_geojson raises it."""
    path = Path(path)
    data = read_source_bytes(path, WHAT)
    key = digest_of(json.dumps({"format": POSITIONS_FORMAT}), (*sources(),), PACKAGES)
    if key is None:
        return airport_from_bytes(data, path.name), "projected, not cached (a source or package not found)"
    key = hashlib.sha256(key.encode() + hashlib.sha256(data).digest()).hexdigest()
    folder = cache_root() / "airports" if folder is None else Path(folder)
    where = folder / f"airport-{key[:40]}.json"
    try:
        known = load(where, key)
    except Exception:  # noqa: BLE001 - missing, stale, truncated, corrupt in any way: projected again
        known = None
    if known is not None:
        try:
            airport = airport_from_bytes(data, path.name, known)
            if near_projection(airport):
                return airport, "cache"
        except ValueError:  # positions of other nodes (Airport.use_positions): projected again
            pass
    airport = airport_from_bytes(data, path.name)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        save(airport, where, key)
    except OSError as exc:
        return airport, f"projected, not cached ({exc.strerror or exc})"
    remove_stale_temporaries(where)
    return airport, "projected"


def save(airport: Airport, path: Path, key: str) -> None:
    """Write the positions of an airport's nodes and runway ends and the key to path atomically."""
    body = {"nodes": {i: airport.xy(i).tolist() for i in airport.nodes},
            "runways": [airport.runway_xy(rw).tolist() for rw in airport.runways]}
    doc = {"format": POSITIONS_FORMAT, "key": key, "digest": _digest(body), "positions": body}
    write_atomic(Path(path), (json.dumps(doc, sort_keys=True) + "\n").encode())


def load(path: Path, key: str) -> tuple[dict[str, np.ndarray], list[np.ndarray]]:
    """(nodes' positions by id, runway ends' positions) [m] in path; ValueError (or OSError, KeyError,
    TypeError) when it is not a whole table for key."""
    doc = json.loads(read_cache_file(Path(path)))
    if doc.get("format") != POSITIONS_FORMAT or doc.get("key") != key:
        raise ValueError("an airport positions file for another key or format")
    body = doc["positions"]
    if _digest(body) != doc.get("digest"):
        raise ValueError("an airport positions file whose positions do not match their digest")
    nodes = {str(i): _array(p, (2,)) for i, p in body["nodes"].items()}
    return nodes, [_array(p, (2, 2)) for p in body["runways"]]


def near_projection(airport: Airport, tolerance_m: float = PLAUSIBLE_M) -> bool:
    """Whether every node's and runway end's position read back is within tolerance_m of where its lat/lon
    lies by spherical_aeqd, an estimate without pyproj: positions edited by hand with their digest made again
    (a node moved off its taxiway) are so projected again, never used."""
    lat0, lon0 = airport.ref_lat, airport.ref_lon
    points = [(n.lat, n.lon, airport.xy(i)) for i, n in airport.nodes.items()]
    for rw in airport.runways:
        points += [(e.lat, e.lon, xy) for e, xy in zip(rw.ends, airport.runway_xy(rw))]
    for lat, lon, (x, y) in points:
        ex, ey = spherical_aeqd(lat0, lon0, lat, lon)
        if not math.hypot(ex - x, ey - y) <= tolerance_m:
            return False
    return True


def spherical_aeqd(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """(x east, y north) [m] of lat/lon [deg] by the azimuthal equidistant projection about (lat0, lon0) [deg] on
    the sphere of WGS84's Gaussian radius there, latitude and longitude differences scaled by the ellipsoid's
    radii of curvature: within 0.35 m of LocalFrame's (ellipsoidal) projection up to 20 km from the origin."""
    p0 = math.radians(lat0)
    w = math.sqrt(1.0 - _E2 * math.sin(p0) ** 2)
    meridian, normal = _A * (1.0 - _E2) / w**3, _A / w
    r = math.sqrt(meridian * normal)
    p1, p2 = p0, p0 + math.radians(lat - lat0) * meridian / r
    dl = math.radians(math.remainder(lon - lon0, 360.0)) * normal / r
    s1, c1, s2, c2 = math.sin(p1), math.cos(p1), math.sin(p2), math.cos(p2)
    c = math.acos(max(-1.0, min(1.0, s1 * s2 + c1 * c2 * math.cos(dl))))
    az = math.atan2(c2 * math.sin(dl), c1 * s2 - s1 * c2 * math.cos(dl))
    return r * c * math.sin(az), r * c * math.cos(az)


def _array(values, shape: tuple[int, ...]) -> np.ndarray:
    out = np.array(values, dtype=np.float64)
    if out.shape != shape or not np.all(np.isfinite(out)):
        raise ValueError(f"expected {shape} finite positions, got {values!r}")
    return out


def _digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
