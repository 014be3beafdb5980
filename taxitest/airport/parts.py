"""What one source file contributes to an airport, before the sources are combined.

Each importer returns an AirportParts; taxitest.airport.combine merges several into one Airport.
Heights are [m] and positions lat/lon [deg] here already; feet stay inside the importers.
"""

from __future__ import annotations

import csv
import io
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from taxitest.airport.model import Edge, Node, Runway
from taxitest.errors import InputError


@dataclass
class AirportParts:
    """The pieces of an airport found in one file; any of them may be empty."""

    source: str  # provenance line: file name, its format, its digest
    kind: str = ""  # "groundnet", "apt.dat", "runways" (OurAirports) or "reference" (airportsdata)
    icao: str = ""
    name: str = ""
    ref_lat: float | None = None  # airport reference point [deg]
    ref_lon: float | None = None
    elevation_m: float | None = None
    nodes: dict[str, Node] = field(default_factory=dict)  # the taxi network's nodes (stands on it included)
    edges: list[Edge] = field(default_factory=list)
    runway_node_ids: set[str] = field(default_factory=set)  # nodes the source puts on a runway
    hold_short_ids: set[str] = field(default_factory=set)  # hold points the source marks itself
    # apt.dat 1204: edges inside a runway's active zone
    active_zone_edges: set[frozenset[str]] = field(default_factory=set)
    ramp_starts: list[Node] = field(default_factory=list)  # stands not on the network, to be joined
    runways: list[Runway] = field(default_factory=list)

    @property
    def has_network(self) -> bool:
        return bool(self.edges)


MAX_FILE_BYTES = 64 * 1024 * 1024  # an airport file larger than this is refused before it is read [bytes]


def check_source_file(path: Path, what: str) -> int:
    """The size [bytes] of an airport file, after checking that it is a regular file of at most
    MAX_FILE_BYTES (a FIFO or /dev/zero would block or never end). Otherwise an InputError."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise InputError(f"{path}: is {kind}; expected {what} (a regular file)")
    if info.st_size > MAX_FILE_BYTES:
        raise InputError(
            f"{path}: {info.st_size / 2**20:.0f} MiB; expected {what} of at most {MAX_FILE_BYTES // 2**20} MiB"
        )
    return info.st_size


def read_source_bytes(path: Path, what: str) -> bytes:
    """The bytes of an airport file, checked by check_source_file first."""
    check_source_file(path, what)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    if len(data) > MAX_FILE_BYTES:  # it grew while we read it
        raise InputError(f"{path}: more than {MAX_FILE_BYTES // 2**20} MiB; expected {what} of at most that")
    return data


def file_digest(data: bytes) -> str:
    """Short SHA-256 of a file's bytes, for provenance lines."""
    import hashlib

    return hashlib.sha256(data).hexdigest()[:12]


def open_csv_table(path: Path, required: tuple[str, ...], what: str) -> tuple[bytes, csv.DictReader]:
    """A CSV file's bytes (for its digest) and a DictReader over it; a missing file or column is an
    InputError naming the file and what was expected (what: e.g. "an OurAirports runways.csv")."""
    data = read_source_bytes(path, what)
    reader = csv.DictReader(io.StringIO(data.decode("utf-8", errors="replace")))
    missing = [c for c in required if c not in (reader.fieldnames or [])]
    if missing:
        raise InputError(f"{path.name}: line 1: missing column(s) {', '.join(missing)}; expected {what}")
    return data, reader
