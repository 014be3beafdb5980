"""The project's own airport file: a GeoJSON FeatureCollection that GIS tools open as it is.

Nodes are Points, edges LineStrings from node a to node b (exactly those two positions: an edge is
straight between its nodes, so a line that bends or ends elsewhere is refused, never redrawn), runways
LineStrings between their two ends; each feature's properties say which ("feature": "node" | "edge" |
"runway") and carry the model's fields. The top-level member "airport" holds the metadata and the provenance lines.
Coordinates are [lon, lat] in degrees (GeoJSON order). One feature per line, so diffs stay readable.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from taxitest.airport.checks import check_airport
from taxitest.airport.model import Airport, Edge, Node, NodeKind, Runway, RunwayEnd
from taxitest.airport.parts import read_source_bytes
from taxitest.errors import InputError

FORMAT = "taxitest-airport 1"


def airport_to_geojson(airport: Airport) -> dict:
    """The GeoJSON object of an airport (see the module docstring)."""
    features = [_node_feature(n) for n in airport.nodes.values()]
    features += [_edge_feature(e, airport) for e in airport.edges]
    features += [_runway_feature(r) for r in airport.runways]
    return {
        "type": "FeatureCollection",
        "airport": {
            "format": FORMAT,
            "icao": airport.icao,
            "name": airport.name,
            "ref_lat": airport.ref_lat,
            "ref_lon": airport.ref_lon,
            "elevation_m": airport.elevation_m,
            "sources": list(airport.sources),
        },
        "features": features,
    }


def geojson_text(airport: Airport) -> str:
    """The file's text: the metadata block, then one feature per line."""
    doc = airport_to_geojson(airport)
    head = json.dumps({"type": doc["type"], "airport": doc["airport"]}, indent=1, ensure_ascii=False, allow_nan=False)
    lines = ",\n".join(
        json.dumps(f, ensure_ascii=False, allow_nan=False, separators=(",", ":")) for f in doc["features"]
    )
    return head[:-2] + ',\n "features": [\n' + lines + "\n ]\n}\n"


def write_geojson(airport: Airport, path: str | Path) -> None:
    """Write the airport file, after reading the text back the way load_airport will: a file that
    the loader would reject is never written."""
    path = Path(path)
    text = geojson_text(airport)
    airport_from_geojson(json.loads(text), path.name)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot write the airport file ({exc.strerror})") from None


def _node_feature(n: Node) -> dict:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [n.lon, n.lat]},
        "properties": {
            "feature": "node",
            "id": n.id,
            "name": n.name,
            "kind": n.kind.value,
            "heading_deg": n.heading_deg,
            "derived": n.derived,
        },
    }


def _edge_feature(e: Edge, airport: Airport) -> dict:
    a, b = airport.nodes[e.a], airport.nodes[e.b]
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": [[a.lon, a.lat], [b.lon, b.lat]]},
        "properties": {
            "feature": "edge",
            "a": e.a,
            "b": e.b,
            "taxiway": e.taxiway,
            "width_m": e.width_m,
            "one_way": e.one_way,
            "runway": e.runway,
            "derived": e.derived,
            "pushback": e.pushback,
        },
    }


def _runway_feature(r: Runway) -> dict:
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": [[e.lon, e.lat] for e in r.ends]},
        "properties": {
            "feature": "runway",
            "name": r.name,
            "width_m": r.width_m,
            "ends": [
                {
                    "ident": e.ident,
                    "elevation_m": e.elevation_m,
                    "heading_deg": e.heading_deg,
                    "displaced_threshold_m": e.displaced_threshold_m,
                    "node": e.node,
                }
                for e in r.ends
            ],
        },
    }


class _Checker:
    """Typed access to JSON values with one-line errors naming the file and the feature."""

    def __init__(self, label: str):
        self.label = label

    def fail(self, where: str, what: str):
        raise InputError(f"{self.label}: {where}: {what}")

    def get(self, obj: dict, key: str, types, where: str, optional: bool = False):
        if key not in obj:
            if optional:
                return None
            self.fail(where, f"missing {key!r}")
        value = obj[key]
        if value is None and optional:
            return None
        if isinstance(value, bool) and bool not in types:
            self.fail(where, f"{key!r} is {value!r}; expected {'/'.join(t.__name__ for t in types)}")
        if not isinstance(value, types):
            self.fail(where, f"{key!r} is {value!r}; expected {'/'.join(t.__name__ for t in types)}")
        if isinstance(value, float) and not math.isfinite(value):
            self.fail(where, f"{key!r} is not finite")
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 1e15:
            self.fail(where, f"{key!r} is {value:.3g}; out of range")
        return value

    def number(self, obj, key, where, optional=False) -> float | None:
        value = self.get(obj, key, (int, float), where, optional)
        return None if value is None else float(value)

    def position(self, coordinates, where: str) -> tuple[float, float]:
        """[lon, lat] -> (lat, lon) [deg], checked."""
        if (
            not isinstance(coordinates, list)
            or len(coordinates) < 2
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in coordinates[:2])
        ):
            self.fail(where, f"coordinates {_short(coordinates)}; expected [lon, lat] in degrees")
        if not all(isinstance(c, float) or abs(c) <= 180 for c in coordinates[:2]):
            self.fail(where, f"coordinates {_short(coordinates)} are not [lon, lat] in degrees")
        lon, lat = float(coordinates[0]), float(coordinates[1])
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            self.fail(where, f"coordinates {coordinates!r} are not [lon, lat] in degrees")
        return lat, lon


WHAT = "a taxitest airport file (.geojson)"


def read_geojson(path: str | Path) -> Airport:
    """Read an airport file written by write_geojson. Malformed -> InputError naming the line or feature."""
    path = Path(path)
    return airport_from_bytes(read_source_bytes(path, WHAT), path.name)


def airport_from_bytes(data: bytes, label: str, positions=None) -> Airport:
    """The Airport in an airport file's bytes (see read_geojson); positions: (nodes' positions by id, runway
    ends' positions) [m] known for these bytes (Airport.use_positions), None to project them."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{label}: byte {exc.start}: not UTF-8 text; expected a GeoJSON airport file") from None
    depth = _nesting_depth(text)
    if depth > MAX_NESTING:
        raise InputError(
            f"{label}: JSON nested {depth} levels deep; expected a GeoJSON airport file (at most {MAX_NESTING})"
        )
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{label}: line {exc.lineno}: not valid JSON ({exc.msg}); expected a GeoJSON airport file"
        ) from None
    except RecursionError:  # cannot happen below MAX_NESTING, kept as the last guard
        raise InputError(f"{label}: JSON nested too deeply; expected a GeoJSON airport file") from None
    return airport_from_geojson(doc, label, positions)


MAX_NESTING = 32  # an airport file nests 6 levels deep (runway ends in a feature's properties)


def _nesting_depth(text: str) -> int:
    """The deepest nesting of [ and { in a JSON text, outside strings (a cheap scan, no recursion): the largest
    running sum of +1 per opening and −1 per closing bracket, 0 for none. Strings are matched by the unrolled
    form of "(?:[^"\\]|\\.)*" (the same strings, without an alternation per character)."""
    import re
    from itertools import accumulate

    outside = re.sub(r'"[^"\\]*(?:\\.[^"\\]*)*"', '""', text)
    steps = map(_BRACKET_STEP.__getitem__, re.findall(r"[\[\]{}]", outside))
    return max(accumulate(steps, initial=0))


_BRACKET_STEP = {"[": 1, "{": 1, "]": -1, "}": -1}


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def airport_from_geojson(doc, label: str, positions=None) -> Airport:
    """The Airport in a GeoJSON object (see airport_to_geojson); positions: see airport_from_bytes."""
    check = _Checker(label)
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        check.fail("top level", "expected a GeoJSON FeatureCollection")
    meta = check.get(doc, "airport", (dict,), "top level")
    if meta.get("format") != FORMAT:
        check.fail('"airport"', f"format {meta.get('format')!r}; expected {FORMAT!r}")
    sources = check.get(meta, "sources", (list,), '"airport"')
    airport = Airport(
        icao=check.get(meta, "icao", (str,), '"airport"'),
        name=check.get(meta, "name", (str,), '"airport"'),
        ref_lat=check.number(meta, "ref_lat", '"airport"'),
        ref_lon=check.number(meta, "ref_lon", '"airport"'),
        elevation_m=check.number(meta, "elevation_m", '"airport"'),
        sources=[str(s) for s in sources],
    )
    features = check.get(doc, "features", (list,), "top level")
    pending_edges = []
    for k, feature in enumerate(features):
        where = f"feature {k}"
        if not isinstance(feature, dict):
            check.fail(where, "expected a GeoJSON Feature object")
        props = check.get(feature, "properties", (dict,), where)
        geometry = check.get(feature, "geometry", (dict,), where)
        what = props.get("feature")
        where = f"feature {k} ({what})"
        if what == "node":
            node = _read_node(check, props, geometry, where)
            if node.id in airport.nodes:
                check.fail(where, f"node id {node.id!r} is used twice")
            airport.nodes[node.id] = node
        elif what == "edge":
            pending_edges.append((where, _read_edge(check, props, where), _read_edge_line(check, geometry, where)))
        elif what == "runway":
            airport.runways.append(_read_runway(check, props, geometry, where))
        else:
            check.fail(where, "properties.feature must be 'node', 'edge' or 'runway'")
    for where, edge, _ in pending_edges:
        for end in (edge.a, edge.b):
            if end not in airport.nodes:
                check.fail(where, f"edge end {end!r} is not the id of a node feature")
        airport.edges.append(edge)
    if positions is not None:
        airport.use_positions(*positions)
    check_airport(airport, label)
    for where, edge, line in pending_edges:  # after the checks: the reference point makes a frame now
        _check_edge_line(check, airport, edge, line, where)
    return airport


EDGE_END_TOLERANCE_M = 1.0  # an edge's line ends this close to its nodes [m] (the writer puts them exactly there)


def _read_edge_line(check: _Checker, geometry: dict, where: str) -> list[tuple[float, float]]:
    """The (lat, lon) [deg] of an edge's two line positions, each checked like a node's."""
    coordinates = geometry.get("coordinates")
    if geometry.get("type") != "LineString" or not isinstance(coordinates, list) or len(coordinates) < 2:
        check.fail(where, "geometry must be a LineString from node a to node b")
    if len(coordinates) != 2:
        check.fail(where, f"the LineString has {len(coordinates)} positions; an edge is straight between its two "
                          "nodes, so expected 2 (split a bent taxiway at a node)")
    return [check.position(c, where) for c in coordinates]


def _check_edge_line(check: _Checker, airport: Airport, edge: Edge, line, where: str) -> None:
    for (lat, lon), node, which in zip(line, (edge.a, edge.b), ("starts", "ends")):
        if (lat, lon) == (airport.nodes[node].lat, airport.nodes[node].lon):
            continue  # at the node (as the writer puts it): a gap of 0, without projecting it
        x, y = airport.frame.to_local(lat, lon)
        gap = float(math.hypot(x - airport.xy(node)[0], y - airport.xy(node)[1]))
        if not gap <= EDGE_END_TOLERANCE_M:
            check.fail(where, f"the LineString {which} {gap:.0f} m from its node {node!r}; expected it at the "
                              f"node (within {EDGE_END_TOLERANCE_M:g} m): move the node or the line")


def _read_node(check: _Checker, props: dict, geometry: dict, where: str) -> Node:
    if geometry.get("type") != "Point":
        check.fail(where, "geometry must be a Point")
    lat, lon = check.position(geometry.get("coordinates"), where)
    kind = check.get(props, "kind", (str,), where)
    try:
        kind = NodeKind(kind)
    except ValueError:
        check.fail(where, f"kind {kind!r}; expected one of {', '.join(k.value for k in NodeKind)}")
    return Node(
        id=check.get(props, "id", (str,), where),
        name=check.get(props, "name", (str,), where),
        lat=lat,
        lon=lon,
        kind=kind,
        heading_deg=check.number(props, "heading_deg", where, optional=True),
        derived=bool(check.get(props, "derived", (bool,), where, optional=True)),
    )


def _read_edge(check: _Checker, props: dict, where: str) -> Edge:
    return Edge(
        a=check.get(props, "a", (str,), where),
        b=check.get(props, "b", (str,), where),
        taxiway=check.get(props, "taxiway", (str,), where, optional=True) or "",
        width_m=check.number(props, "width_m", where, optional=True),
        one_way=bool(check.get(props, "one_way", (bool,), where, optional=True)),
        runway=check.get(props, "runway", (str,), where, optional=True),
        derived=bool(check.get(props, "derived", (bool,), where, optional=True)),
        pushback=bool(check.get(props, "pushback", (bool,), where, optional=True)),
    )


def _read_runway(check: _Checker, props: dict, geometry: dict, where: str) -> Runway:
    coordinates = geometry.get("coordinates")
    if geometry.get("type") != "LineString" or not isinstance(coordinates, list) or len(coordinates) != 2:
        check.fail(where, "geometry must be a LineString between the two runway ends")
    ends_props = check.get(props, "ends", (list,), where)
    if len(ends_props) != 2 or not all(isinstance(e, dict) for e in ends_props):
        check.fail(where, "'ends' must list two runway ends")
    ends = []
    for position, e in zip(coordinates, ends_props):
        lat, lon = check.position(position, where)
        ends.append(
            RunwayEnd(
                ident=check.get(e, "ident", (str,), where),
                lat=lat,
                lon=lon,
                elevation_m=check.number(e, "elevation_m", where, optional=True),
                heading_deg=check.number(e, "heading_deg", where, optional=True),
                displaced_threshold_m=check.number(e, "displaced_threshold_m", where, optional=True) or 0.0,
                node=check.get(e, "node", (str,), where, optional=True),
            )
        )
    return Runway(
        name=check.get(props, "name", (str,), where),
        width_m=check.number(props, "width_m", where, optional=True),
        ends=(ends[0], ends[1]),
    )
