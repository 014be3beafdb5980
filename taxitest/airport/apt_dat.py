"""X-Plane apt.dat reader: runways (100), taxi network (1201, 1202, 1204) and ramp starts (1300).

Only the first airport of the file is read. Rows the testbed does not use are skipped. The taxi
network's node names (1201, the row's last field) are kept as the source gives them; the combiner
keeps those that are unique and names the other nodes after their taxiways. 1204 rows mark the
preceding 1202 edge as inside a runway's active zone; the nodes where the network enters an active
zone become hold-short points.
"""

from __future__ import annotations

import math
from pathlib import Path

from taxitest.airport.checks import runway_length_problem
from taxitest.airport.model import Edge, Node, NodeKind, Runway, RunwayEnd
from taxitest.airport.parts import AirportParts, file_digest, read_source_bytes
from taxitest.errors import InputError
from taxitest.units import FT

_RAMP_KINDS = {"gate": NodeKind.GATE, "hangar": NodeKind.HANGAR, "tie_down": NodeKind.PARKING, "misc": NodeKind.PARKING}
_AIRPORT_HEADERS = {"1", "16", "17"}
# 1202 taxiway_A..F: ICAO Annex 14 code letter; the minimum taxiway width for that letter [m].
_ICAO_TAXIWAY_WIDTH_M = {"A": 7.5, "B": 10.5, "C": 15.0, "D": 18.0, "E": 23.0, "F": 25.0}


def runway_ident(text: str) -> str:
    """A runway end identifier with two digits, as OurAirports writes it: "5" -> "05", "9L" -> "09L"."""
    t = text.strip().upper()
    return "0" + t if t[:1].isdigit() and not t[1:2].isdigit() else t


def _runway_name(name: str) -> str:
    return "/".join(runway_ident(i) for i in name.split("/")) if name else "runway"


class _Rows:
    """Numbered rows of one file, with one-line errors that name the file and line."""

    def __init__(self, label: str, text: str):
        self.label = label
        self.lines = text.splitlines()

    def fail(self, number: int, what: str):
        raise InputError(f"{self.label}: line {number}: {what}")

    def number(self, number: int, fields: list[str], i: int, what: str) -> float:
        if i >= len(fields):
            self.fail(number, f"row {fields[0]} ends early; expected {what} in field {i + 1}")
        try:
            value = float(fields[i])
        except ValueError:
            self.fail(number, f"row {fields[0]}: {what} {fields[i]!r} is not a number")
        if not math.isfinite(value):
            self.fail(number, f"row {fields[0]}: {what} {fields[i]!r} is not finite")
        return value

    def position(self, number: int, fields: list[str], i: int) -> tuple[float, float]:
        lat = self.number(number, fields, i, "latitude")
        lon = self.number(number, fields, i + 1, "longitude")
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            self.fail(number, f"row {fields[0]}: ({lat}, {lon}) is not a latitude/longitude in degrees")
        return lat, lon


def read_apt_dat(path: str | Path) -> AirportParts:
    """Parse an X-Plane apt.dat file (first airport only). Malformed or truncated -> InputError naming the line."""
    path = Path(path)
    data = read_source_bytes(path, "an X-Plane apt.dat file")
    rows = _Rows(path.name, data.decode("utf-8", errors="replace"))
    parts = AirportParts(source="", kind="apt.dat")
    if not rows.lines or rows.lines[0].strip() not in ("I", "A"):
        rows.fail(1, "expected 'I' or 'A' (an X-Plane apt.dat file starts with its origin line)")
    raw_edges: list[tuple[str, str, bool, str, str, int]] = []  # a, b, one_way, kind, name, line
    nodes: dict[str, Node] = {}
    node_lines: dict[str, int] = {}
    ended = False
    header_seen = False
    for number, line in enumerate(rows.lines[2:], start=3):
        fields = line.split()
        if not fields:
            continue
        code = fields[0]
        if code == "99":
            ended = True
            break
        if code in _AIRPORT_HEADERS:
            if header_seen:
                ended = True  # a second airport: only the first is read
                break
            header_seen = True
            if len(fields) < 6:
                rows.fail(number, f"row {code} ends early; expected 'elevation_ft 0 0 ICAO name'")
            parts.elevation_m = rows.number(number, fields, 1, "elevation [ft]") * FT
            parts.icao = fields[4].upper()
            parts.name = " ".join(fields[5:])
        elif code == "100":
            parts.runways.append(_runway(rows, number, fields))
        elif code == "1201":
            if len(fields) < 5:
                rows.fail(number, "row 1201 ends early; expected 'lat lon usage id [name]'")
            lat, lon = rows.position(number, fields, 1)
            node_id = fields[4]
            if node_id in nodes:
                rows.fail(number, f"row 1201: node id {node_id} was already given on line {node_lines[node_id]}")
            nodes[node_id] = Node(node_id, " ".join(fields[5:]), lat, lon)
            node_lines[node_id] = number
        elif code == "1202":
            if len(fields) < 5 or fields[3] not in ("oneway", "twoway"):
                rows.fail(number, "row 1202: expected 'from to oneway|twoway runway|taxiway[_X] [name]'")
            raw_edges.append((fields[1], fields[2], fields[3] == "oneway", fields[4], " ".join(fields[5:]), number))
        elif code == "1204":
            if not raw_edges or raw_edges[-1][5] != _previous_edge_line(rows, number):
                rows.fail(number, "row 1204 must follow a 1202 edge (or another 1204)")
            a, b = raw_edges[-1][:2]
            parts.active_zone_edges.add(frozenset((a, b)))
        elif code == "1300":
            parts.ramp_starts.append(_ramp_start(rows, number, fields, len(parts.ramp_starts) + 1))
    if not ended:
        rows.fail(len(rows.lines), "the file ends without the final row '99' (truncated?)")
    if not header_seen:
        rows.fail(3, "no airport header row (1, 16 or 17) before the end")
    seen = set()
    for a, b, one_way, kind, name, number in raw_edges:
        for end in (a, b):
            if end not in nodes:
                rows.fail(number, f"row 1202: node {end} is not a 1201 taxi node")
        if a == b or frozenset((a, b)) in seen:
            continue
        seen.add(frozenset((a, b)))
        on_runway = kind == "runway"
        if on_runway:
            parts.runway_node_ids.update((a, b))
        width = _ICAO_TAXIWAY_WIDTH_M.get(kind[-1]) if kind.startswith("taxiway_") else None
        parts.edges.append(
            Edge(a, b, name, width, one_way=one_way, runway=_runway_name(name) if on_runway else None)
        )
    connected = {e.a for e in parts.edges} | {e.b for e in parts.edges}
    parts.nodes = {i: n for i, n in nodes.items() if i in connected}
    parts.source = (
        f"{path.name} (X-Plane apt.dat, sha256 {file_digest(data)}): {len(parts.runways)} runways, "
        f"{len(parts.nodes)} taxi nodes, {len(parts.edges)} edges, {len(parts.ramp_starts)} ramp starts"
    )
    return parts


def _previous_edge_line(rows: _Rows, number: int) -> int:
    """The line number of the 1202 row that a 1204 row on `number` belongs to (skipping other 1204s)."""
    k = number - 1
    while k >= 1:
        fields = rows.lines[k - 1].split()
        if fields and fields[0] == "1202":
            return k
        if not fields or fields[0] != "1204":
            return -1
        k -= 1
    return -1


def _runway(rows: _Rows, number: int, fields: list[str]) -> Runway:
    """Row 100: width, 6 surface/lighting fields, then per end: id lat lon displaced_m blastpad_m + 4 more."""
    if len(fields) < 26:
        rows.fail(number, f"row 100 has {len(fields)} fields; expected 26 (width, surface ..., two runway ends)")
    width = rows.number(number, fields, 1, "runway width [m]")
    if width <= 0:
        rows.fail(number, f"row 100: runway width {fields[1]!r} m; expected a width > 0")
    ends = []
    for start in (8, 17):
        lat, lon = rows.position(number, fields, start + 1)
        displaced = rows.number(number, fields, start + 3, "displaced threshold [m]")
        ends.append(RunwayEnd(runway_ident(fields[start]), lat, lon, displaced_threshold_m=displaced))
    (forward, back), length = _headings(ends[0], ends[1])
    problem = runway_length_problem(length)
    if problem:
        rows.fail(number, f"row 100: runway {ends[0].ident}/{ends[1].ident} {problem}")
    for e in ends:
        if not 0 <= e.displaced_threshold_m < length:
            rows.fail(number, f"row 100: runway end {e.ident}: displaced threshold {e.displaced_threshold_m:g} m; "
                              f"expected 0 ≤ d < the runway's {length:.0f} m")
    ends = [RunwayEnd(e.ident, e.lat, e.lon, None, h, e.displaced_threshold_m) for e, h in zip(ends, (forward, back))]
    return Runway(f"{ends[0].ident}/{ends[1].ident}", width, (ends[0], ends[1]))


def _headings(a: RunwayEnd, b: RunwayEnd) -> tuple[tuple[float, float], float]:
    """True headings [deg] of the runway from end a (towards b) and from end b (towards a), and its length [m]."""
    from pyproj import Geod

    forward, back, length = Geod(ellps="WGS84").inv(a.lon, a.lat, b.lon, b.lat)
    return (forward % 360.0, back % 360.0), float(length)


def _ramp_start(rows: _Rows, number: int, fields: list[str], k: int) -> Node:
    """Row 1300: lat lon heading gate|hangar|tie_down|misc aircraft-types name."""
    if len(fields) < 6:
        rows.fail(number, "row 1300 ends early; expected 'lat lon heading gate|hangar|tie_down|misc types name'")
    lat, lon = rows.position(number, fields, 1)
    heading = rows.number(number, fields, 3, "heading [deg]") % 360.0
    kind = _RAMP_KINDS.get(fields[4])
    if kind is None:
        rows.fail(number, f"row 1300: ramp type {fields[4]!r}; expected gate, hangar, tie_down or misc")
    name = " ".join(fields[6:]) or f"Ramp {k}"
    return Node(f"R{k}", name, lat, lon, kind, heading)
