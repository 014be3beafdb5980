"""FlightGear groundnet.xml reader: parkings, taxi nodes and arcs.

Arcs in a groundnet are one-way and usually listed in both directions; a pair a→b, b→a becomes one
two-way Edge, an arc without its reverse stays one_way. Pushback arcs (isPushBackRoute="1") join a
parking to the network; they are kept as edges with pushback=True and the parking's name as taxiway.
Parkings with no arc at all are returned as ramp starts, to be joined to the network by the combiner.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.parsers import expat

from taxitest.airport.model import Edge, Node, NodeKind
from taxitest.airport.parts import AirportParts, file_digest, read_source_bytes
from taxitest.errors import InputError

_HOLD_POINTS = {"normal", "CAT II/III"}


def parse_coordinate(text: str, axis: str) -> float:
    """A groundnet coordinate, 'N40 24.944785' (hemisphere, degrees, decimal minutes) -> signed [deg].

    axis is "lat" or "lon"; plain signed decimal degrees are accepted too. Raises ValueError.
    """
    s = text.strip()
    hemispheres = "NS" if axis == "lat" else "EW"
    limit = 90.0 if axis == "lat" else 180.0
    if s and s[0].upper() in "NSEW":
        if s[0].upper() not in hemispheres:
            raise ValueError(f"hemisphere {s[0]!r} on a {axis}")
        degrees, minutes = s[1:].split()
        d, m = float(degrees), float(minutes)
        if not (0 <= d <= limit and 0 <= m < 60):
            raise ValueError("degrees or minutes out of range")
        value = d + m / 60.0
        value = -value if s[0].upper() in "SW" else value
    else:
        value = float(s)
    if not -limit <= value <= limit:
        raise ValueError("out of range")
    return value


class _Reader:
    """expat handlers collecting parkings, nodes and arcs with their line numbers."""

    def __init__(self, label: str, parser):
        self.label = label
        self.parser = parser
        self.nodes: dict[str, Node] = {}
        self.runway_ids: set[str] = set()
        self.hold_ids: set[str] = set()
        self.parkings: list[str] = []
        self.arcs: list[tuple[str, str, str, bool, int]] = []
        self.root: str | None = None

    def fail(self, tag: str, what: str):
        raise InputError(f"{self.label}: line {self.parser.CurrentLineNumber}: <{tag}>: {what}")

    def need(self, tag: str, attrs: dict, key: str) -> str:
        value = attrs.get(key)
        if value is None or not value.strip():
            self.fail(tag, f"missing attribute {key!r}")
        return value.strip()

    def position(self, tag: str, attrs: dict) -> tuple[float, float]:
        out = []
        for key in ("lat", "lon"):
            raw = self.need(tag, attrs, key)
            try:
                out.append(parse_coordinate(raw, key))
            except ValueError:
                self.fail(tag, f"{key}={raw!r} is not a coordinate like 'N40 24.944785' or decimal degrees")
        return out[0], out[1]

    def start(self, tag: str, attrs: dict):
        if self.root is None:
            self.root = tag
            if tag != "groundnet":
                self.fail(tag, "the root element must be <groundnet> (a FlightGear groundnet file)")
        if tag == "Parking":
            self.parking(attrs)
        elif tag == "node":
            self.node(attrs)
        elif tag == "arc":
            a, b = self.need(tag, attrs, "begin"), self.need(tag, attrs, "end")
            pushback = attrs.get("isPushBackRoute", "0").strip() == "1"
            self.arcs.append((a, b, attrs.get("name", "").strip(), pushback, self.parser.CurrentLineNumber))

    def new_id(self, tag: str, attrs: dict) -> str:
        index = self.need(tag, attrs, "index")
        if index in self.nodes:
            self.fail(tag, f"index {index} is used twice (parkings and nodes share one index space)")
        return index

    def parking(self, attrs: dict):
        index = self.new_id("Parking", attrs)
        lat, lon = self.position("Parking", attrs)
        name = attrs.get("name", "").strip()
        number = attrs.get("number", "").strip()
        if number and number.lower() != "undefined":
            name += number
        heading = attrs.get("heading", "").strip()
        try:
            heading_deg = float(heading) if heading else None
        except ValueError:
            heading_deg = math.nan
        if heading_deg is not None:
            if not math.isfinite(heading_deg):
                self.fail("Parking", f"heading={heading!r} is not a finite number of degrees")
            heading_deg %= 360.0
        kind = NodeKind.GATE if attrs.get("type", "").strip() == "gate" else NodeKind.PARKING
        self.nodes[index] = Node(index, name or f"Parking {index}", lat, lon, kind, heading_deg)
        self.parkings.append(index)

    def node(self, attrs: dict):
        index = self.new_id("node", attrs)
        lat, lon = self.position("node", attrs)
        self.nodes[index] = Node(index, "", lat, lon)
        if attrs.get("isOnRunway", "0").strip() == "1":
            self.runway_ids.add(index)
        if attrs.get("holdPointType", "none").strip() in _HOLD_POINTS:
            self.hold_ids.add(index)


def merge_arcs(arcs, label: str, known) -> list[Edge]:
    """One-way arcs -> Edges: a pair listed in both directions is one two-way edge (first arc's order)."""
    first: dict[tuple[str, str], tuple[str, bool]] = {}
    for a, b, name, pushback, line in arcs:
        for end in (a, b):
            if end not in known:
                raise InputError(f"{label}: line {line}: <arc begin={a} end={b}>: no Parking or node has index {end}")
        if a != b and (a, b) not in first:
            first[(a, b)] = (name, pushback)
    edges, merged = [], set()
    for (a, b), (name, pushback) in first.items():
        if (a, b) in merged:
            continue
        reverse = first.get((b, a))
        if reverse is not None:
            merged.add((b, a))
            name = name or reverse[0]
            pushback = pushback or reverse[1]
        edges.append(Edge(a, b, name, one_way=reverse is None, pushback=pushback))
    return edges


def read_groundnet(path: str | Path) -> AirportParts:
    """Parse a FlightGear groundnet.xml file. Malformed or truncated XML -> InputError naming the line."""
    path = Path(path)
    label = path.name
    data = read_source_bytes(path, "a FlightGear groundnet file")
    parser = expat.ParserCreate()
    reader = _Reader(label, parser)
    parser.StartElementHandler = reader.start
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        what = expat.errors.messages.get(exc.code, str(exc)) if hasattr(expat.errors, "messages") else str(exc)
        raise InputError(
            f"{label}: line {exc.lineno}: not well-formed XML ({what}); expected a complete FlightGear groundnet"
        ) from None
    if reader.root is None:
        raise InputError(f"{label}: line 1: empty file; expected a FlightGear groundnet <groundnet> element")
    edges = merge_arcs(reader.arcs, label, reader.nodes)
    connected = {e.a for e in edges} | {e.b for e in edges}
    nodes = {i: n for i, n in reader.nodes.items() if i in connected}
    ramp_starts = [reader.nodes[i] for i in reader.parkings if i not in connected]
    dropped = len(reader.nodes) - len(nodes) - len(ramp_starts)
    icao = label.split(".")[0].upper()
    return AirportParts(
        kind="groundnet",
        source=(
            f"{label} (FlightGear groundnet, sha256 {file_digest(data)}): {len(reader.parkings)} parkings, "
            f"{len(reader.nodes) - len(reader.parkings)} taxi nodes, {len(reader.arcs)} arcs"
            + (f"; {dropped} taxi nodes without arcs dropped" if dropped else "")
        ),
        icao=icao if 3 <= len(icao) <= 4 and icao.isalnum() else "",
        nodes=nodes,
        edges=edges,
        runway_node_ids=reader.runway_ids & connected,
        hold_short_ids=reader.hold_ids & connected,
        ramp_starts=ramp_starts,
    )
