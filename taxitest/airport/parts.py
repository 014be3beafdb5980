"""What one source file contributes to an airport, before the sources are combined.

Each importer returns an AirportParts; taxitest.airport.combine merges several into one Airport.
Heights are [m] and positions lat/lon [deg] here already; feet stay inside the importers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from taxitest.airport.model import Edge, Node, Runway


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
    active_zone_edges: set[frozenset[str]] = field(default_factory=set)  # apt.dat 1204: edges inside a runway's active zone
    ramp_starts: list[Node] = field(default_factory=list)  # stands not on the network, to be joined
    runways: list[Runway] = field(default_factory=list)

    @property
    def has_network(self) -> bool:
        return bool(self.edges)


def file_digest(data: bytes) -> str:
    """Short SHA-256 of a file's bytes, for provenance lines."""
    import hashlib

    return hashlib.sha256(data).hexdigest()[:12]
