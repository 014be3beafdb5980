"""The airport: named nodes with lat/lon, taxiway edges, runways, and a local ENU frame.

Geometry inside is SI in the airport's local frame (see taxitest.frames); lat/lon [deg] are kept
on the nodes because that is what the source files and the outputs speak.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property

import numpy as np

from taxitest.errors import InputError, nearest_choice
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
    derived: bool = False  # made by the importer, not in the source data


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


@dataclass(frozen=True)
class RunwayEnd:
    ident: str  # "10", "28", "05"
    lat: float
    lon: float
    elevation_m: float | None = None
    heading_deg: float | None = None  # true [deg]
    displaced_threshold_m: float = 0.0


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

    @cached_property
    def frame(self) -> LocalFrame:
        return LocalFrame(self.ref_lat, self.ref_lon, self.elevation_m)

    @cached_property
    def _xy(self) -> dict[str, np.ndarray]:
        ids = list(self.nodes)
        x, y = self.frame.to_local(
            np.array([self.nodes[i].lat for i in ids]), np.array([self.nodes[i].lon for i in ids])
        )
        return {i: np.array([xi, yi]) for i, xi, yi in zip(ids, np.atleast_1d(x), np.atleast_1d(y))}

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

    def runway_end(self, ident: str) -> RunwayEnd:
        """A runway end by its identifier ("10", "05" or "5")."""
        wanted = ident.strip().upper().lstrip("0") or "0"
        for rw in self.runways:
            for end in rw.ends:
                if (end.ident.upper().lstrip("0") or "0") == wanted:
                    return end
        choices = [e.ident for rw in self.runways for e in rw.ends]
        raise InputError(f"{self.icao}: no runway end {ident!r}; the runway ends are {', '.join(choices)}")

    def find_node(self, name: str) -> Node:
        """A node by id or name (case-insensitive, spaces/underscores alike). Unknown -> InputError."""
        if name in self.nodes:
            return self.nodes[name]
        key = _fold(name)
        matches = [n for n in self.nodes.values() if _fold(n.name) == key or _fold(n.id) == key]
        if len(matches) == 1:
            return matches[0]
        if len(matches) > 1:
            ids = ", ".join(n.id for n in matches)
            raise InputError(f"{self.icao}: node name {name!r} is ambiguous (ids {ids}); use an id")
        names = sorted({n.name for n in self.nodes.values() if n.name})
        hint = nearest_choice(name, names)
        more = f"; did you mean {hint!r}?" if hint else f"; named nodes: {', '.join(names[:12])}{' …' if len(names) > 12 else ''}"
        raise InputError(f"{self.icao}: no node named {name!r}{more}")


def _fold(s: str) -> str:
    return " ".join(s.replace("_", " ").replace("-", " ").lower().split())
