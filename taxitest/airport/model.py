"""The airport: named nodes with lat/lon, taxiway edges, runways, and a local ENU frame.

Geometry inside is SI in the airport's local frame (see taxitest.frames); lat/lon [deg] are kept
on the nodes because that is what the source files and the outputs speak.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property

import numpy as np

from taxitest.errors import InputError
from taxitest.frames import LocalFrame


class NodeKind(str, Enum):
    PARKING = "parking"
    HANGAR = "hangar"
    GATE = "gate"
    INTERSECTION = "intersection"
    HOLD_SHORT = "hold_short"
    RUNWAY = "runway"

    @property
    def is_stand(self) -> bool:
        """Parking, hangar or gate: places an aircraft starts from or returns to."""
        return self in (NodeKind.PARKING, NodeKind.HANGAR, NodeKind.GATE)


@dataclass(frozen=True)
class Node:
    """A point of the taxi network. id is unique; name is what people call it (may repeat ids)."""

    id: str
    name: str
    lat: float
    lon: float
    kind: NodeKind = NodeKind.INTERSECTION
    heading_deg: float | None = None  # stands: the parked heading, true [deg]
    derived: bool = False  # made, renamed or reclassified by the importer (not as in the source data)


@dataclass(frozen=True)
class Edge:
    """A taxiway (or runway) segment between two node ids. Two-way unless one_way (then a -> b only)."""

    a: str
    b: str
    taxiway: str = ""
    width_m: float | None = None
    one_way: bool = False
    runway: str | None = None  # runway name (e.g. "10/28") when the segment lies on that runway
    derived: bool = False  # e.g. a ramp start joined to the network by the importer
    pushback: bool = False  # a FlightGear pushback route (taxiway holds the parking's name)


@dataclass(frozen=True)
class RunwayEnd:
    ident: str  # "10", "28", "05"
    lat: float
    lon: float
    elevation_m: float | None = None
    heading_deg: float | None = None  # true [deg]
    displaced_threshold_m: float = 0.0
    node: str | None = None  # id of the network node where a departure from this end enters the runway


@dataclass(frozen=True)
class Runway:
    name: str  # "10/28"
    width_m: float | None
    ends: tuple[RunwayEnd, RunwayEnd]


@dataclass
class Airport:
    """An airport's taxi network in one place. Build it with the importers or airport.geojson_file."""

    icao: str
    name: str
    ref_lat: float
    ref_lon: float
    elevation_m: float
    nodes: dict[str, Node] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)
    runways: list[Runway] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)  # provenance: one line per input file
    file: str | None = None  # the file it was loaded from (taxitest.airport.load_airport), for the run's provenance

    @cached_property
    def frame(self) -> LocalFrame:
        return LocalFrame(self.ref_lat, self.ref_lon, self.elevation_m)

    @cached_property
    def _xy(self) -> dict[str, np.ndarray]:
        return nodes_xy(self.frame, self.nodes)

    def xy(self, node_id: str) -> np.ndarray:
        """Local position [m] of a node."""
        return self._xy[node_id]

    def edge_length(self, edge: Edge) -> float:
        """Straight length of an edge in the local frame [m]."""
        return float(np.linalg.norm(self.xy(edge.b) - self.xy(edge.a)))

    def track_coordinates(self, edge: Edge, point) -> tuple[float, float]:
        """(s, d) of a local point [m] on an edge: along-track from a, cross-track (left of a->b positive)."""
        a, b = self.xy(edge.a), self.xy(edge.b)
        t = (b - a) / np.linalg.norm(b - a)
        r = np.asarray(point, dtype=float) - a
        return float(t @ r), float(t[0] * r[1] - t[1] * r[0])

    def stands(self) -> list[Node]:
        return [n for n in self.nodes.values() if n.kind.is_stand]

    def nodes_of_kind(self, *kinds: NodeKind) -> list[Node]:
        return [n for n in self.nodes.values() if n.kind in kinds]

    def runway_xy(self, runway: Runway) -> np.ndarray:
        """Local positions [m] of a runway's two ends, shape (2, 2): rows are ends[0], ends[1]."""
        known = self.__dict__.get("_runways_xy", {}).get(runway)
        return runway_ends_xy(self.frame, runway) if known is None else known.copy()

    def use_positions(self, nodes_xy: dict[str, np.ndarray], runways_xy: list[np.ndarray]) -> None:
        """Take the local positions [m] of every node (by id) and of each runway's ends (in self.runways' order)
        as the frame projected them before (taxitest.airport.positions reads them from its cache), instead of
        projecting them again: xy and runway_xy then need no pyproj. ValueError when they are not the
        positions of this airport's nodes and runways."""
        if set(nodes_xy) != set(self.nodes) or len(runways_xy) != len(self.runways):
            raise ValueError("positions of other nodes or runways than this airport's")
        self.__dict__["_xy"] = {i: nodes_xy[i] for i in self.nodes}  # the cached_property's value
        self.__dict__["_runways_xy"] = dict(zip(self.runways, runways_xy))

    def runway_named(self, name: str) -> Runway:
        """A runway by its name ("10/28"); either order of the ends and leading zeros are accepted."""
        wanted = {ident_key(i) for i in name.split("/")}
        for rw in self.runways:
            if {ident_key(e.ident) for e in rw.ends} == wanted:
                return rw
        raise InputError(f"{self.icao}: no runway {name!r}; the runways are {', '.join(r.name for r in self.runways)}")

    def find_node(self, name: str) -> Node:
        """A node by what a user types: its name, a runway end ("RWY 28", "28"), or its id ("id:103").
        See taxitest.airport.lookup for the order; unknown or ambiguous -> InputError."""
        from taxitest.airport.lookup import find_place

        return find_place(self, name).node


def nodes_xy(frame: LocalFrame, nodes: dict[str, Node]) -> dict[str, np.ndarray]:
    """Local positions [m] of nodes, by id."""
    ids = list(nodes)
    x, y = frame.to_local(np.array([nodes[i].lat for i in ids]), np.array([nodes[i].lon for i in ids]))
    return {i: np.array([xi, yi]) for i, xi, yi in zip(ids, np.atleast_1d(x), np.atleast_1d(y))}


def runway_ends_xy(frame: LocalFrame, runway: Runway) -> np.ndarray:
    """Local positions [m] of a runway's two ends, shape (2, 2): rows are ends[0], ends[1]."""
    x, y = frame.to_local(np.array([e.lat for e in runway.ends]), np.array([e.lon for e in runway.ends]))
    return np.column_stack([x, y])


def ident_key(ident: str) -> str:
    """A runway end identifier as runway lookups compare it: "05", "5" and " 5 " are one end."""
    return ident.strip().upper().lstrip("0") or "0"


def fold_name(s: str) -> str:
    """A name as find_node compares it: case, spaces, '_' and '-' do not matter."""
    return " ".join(s.replace("_", " ").replace("-", " ").lower().split())
