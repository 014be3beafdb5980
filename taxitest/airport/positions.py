"""The local positions of an airport file's nodes and runway ends, kept on disk, so that loading an unchanged
file checks it on positions projected before, without importing pyproj (about 0.07 s of a run's start).

The projection (taxitest.frames.LocalFrame, pyproj) stays the definition of a position; the cache only stores
what it returned. One JSON file per airport file content in <cache root>/airports (the root: see
taxitest.disk_cache), named by its key: a SHA-256 of the file's bytes, the source text of taxitest/airport/,
taxitest/frames.py and this module, and the versions of numpy and pyproj. Floats are written as Python's repr,
which reads back as the same float (tests/airport/test_positions.py). Every check of the loader runs as
before, on those positions. A file is written atomically after the airport passed its checks and holds its
key and a digest of its positions; one whose key, digest or layout does not match (stale, truncated,
corrupt), or whose nodes are not the airport's, is projected again and replaced, never used. A cache folder
that cannot be read or written only costs the projection.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from taxitest.airport.geojson_file import WHAT, airport_from_bytes
from taxitest.airport.model import Airport
from taxitest.airport.parts import read_source_bytes
from taxitest.disk_cache import cache_root, digest_of, read_cache_file, remove_stale_temporaries, write_atomic

POSITIONS_FORMAT = 1  # the file layout below; part of every key
PACKAGES = ("numpy", "pyproj")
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
            return airport_from_bytes(data, path.name, known), "cache"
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


def _array(values, shape: tuple[int, ...]) -> np.ndarray:
    out = np.array(values, dtype=np.float64)
    if out.shape != shape or not np.all(np.isfinite(out)):
        raise ValueError(f"expected {shape} finite positions, got {values!r}")
    return out


def _digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
