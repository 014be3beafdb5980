"""Combine the parts read from several source files into one Airport, deriving what they lack.

What is derived (every derived node or edge carries derived=True):
- runway membership: a node the network puts on a runway belongs to the runway whose centreline
  (between the two ends, 30 m beyond each) passes within half its width + 10 m; edges joining two
  nodes of one runway get runway="10/28"; consecutive nodes along a runway that no edge joins are
  joined by a derived runway edge, so that the network runs along each runway;
- hold-short points: a taxiway node next to a runway node (or, in apt.dat, where the network enters
  a 1204 active zone) becomes kind HOLD_SHORT;
- ramp starts that are not on the network are joined by one straight edge to the nearest
  intersection (not a runway, hold-short or stand node);
- names: see name_nodes.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace

import numpy as np

from taxitest.airport.checks import MIN_SEPARATION_M, check_airport, colocated_pairs, reference_problem
from taxitest.airport.lookup import nearest_end_nodes
from taxitest.airport.model import Airport, Edge, Node, NodeKind, Runway, fold_name as _fold, nodes_xy, runway_ends_xy
from taxitest.airport.parts import AirportParts
from taxitest.errors import InputError, warn_input
from taxitest.frames import LocalFrame

RUNWAY_OVERRUN_M = 30.0  # a runway node may lie this far beyond a runway end [m]
RUNWAY_MARGIN_M = 10.0  # ... and this far outside the runway's half width [m]
DEFAULT_RUNWAY_WIDTH_M = 45.0


def combine(parts: list[AirportParts], icao: str | None = None, name: str | None = None) -> Airport:
    """One Airport from the parts of several files: exactly one of them must hold a taxi network."""
    networks = [p for p in parts if p.has_network]
    if len(networks) != 1:
        given = ", ".join(p.source.split(" ")[0] for p in networks) or "none of the files"
        raise InputError(
            f"expected exactly one taxi network (a groundnet.xml or an apt.dat with 1201/1202 rows); found {given}"
        )
    net = networks[0]
    label = net.source.split(" ")[0]
    reference = [p for p in parts if p.ref_lat is not None]
    ordered = reference + [p for p in parts if p not in reference]
    icao = (icao or next((p.icao for p in ordered if p.icao), "") or "ZZZZ").upper()
    name = name or next((p.name for p in ordered if p.name), icao)
    runways = _pick_runways(parts)
    if not runways:
        warn_input(
            f"{label}: no runway data, so runway ends cannot be goals ('RWY 28'); import it with --runways FILE "
            "(an OurAirports runways.csv or an apt.dat with runway rows)"
        )
    nodes = dict(net.nodes)
    for stand in (s for p in parts for s in p.ramp_starts):
        free = _free_id(stand.id, nodes)
        nodes[free] = replace(stand, id=free)
    if reference:
        ref_lat, ref_lon = reference[0].ref_lat, reference[0].ref_lon
    else:
        ref_lat = float(np.mean([n.lat for n in nodes.values()]))
        ref_lon = float(np.mean([n.lon for n in nodes.values()]))
    elevation = next((p.elevation_m for p in ordered if p.elevation_m is not None), None)
    if elevation is None:
        heights = [e.elevation_m for r in runways for e in r.ends if e.elevation_m is not None]
        elevation = float(np.mean(heights)) if heights else 0.0

    problem = reference_problem(ref_lat, ref_lon, elevation)
    if problem:
        raise InputError(f"{label}: {problem}")
    frame = LocalFrame(ref_lat, ref_lon, elevation)
    xy = nodes_xy(frame, nodes)
    net = _merge_colocated(net, nodes, xy, label)
    ids = list(nodes)
    lines = [_Centreline(r, frame) for r in runways]

    members = _runway_members(net.runway_node_ids, xy, lines)
    for i in net.runway_node_ids:
        nodes[i] = replace(nodes[i], kind=NodeKind.RUNWAY)
    if lines:
        edges = [_label_runway_edge(e, members, lines, xy) for e in net.edges]
    else:  # no runway data: an edge joining two runway nodes lies on "a runway"
        on = net.runway_node_ids
        edges = [replace(e, runway=e.runway or "runway") if e.a in on and e.b in on else e for e in net.edges]
    edges += _runway_chains(edges, members, lines, xy)
    holds = _hold_shorts(nodes, edges, net)
    for i, derived in holds.items():
        nodes[i] = replace(nodes[i], kind=NodeKind.HOLD_SHORT, derived=nodes[i].derived or derived)
    ramp_ids = [i for i in ids if i not in net.nodes]
    links = _join_ramp_starts(ramp_ids, nodes, xy)
    edges += links
    node_of_end = nearest_end_nodes(
        [(end.ident, here, members[ln.runway.name]) for ln in lines for end, here in zip(ln.runway.ends, ln.ends)], xy)
    end_nodes = {i: ident for ident, i in node_of_end.items()}
    names = name_nodes(nodes, edges, members, lines, xy, end_nodes)
    nodes = {i: replace(n, name=names[i]) for i, n in nodes.items()}
    runways = [
        replace(rw, ends=tuple(replace(e, node=node_of_end.get(e.ident)) for e in rw.ends)) for rw in runways
    ]

    longest = max((float(np.linalg.norm(xy[e.a] - xy[e.b])) for e in links), default=0.0)
    derived_note = (
        f"derived by taxitest: {sum(holds.values())} hold-short nodes, "
        f"{sum(1 for e in edges if e.derived and e.runway)} runway edges along the runway centrelines, "
        f"{len(links)} ramp-start links (longest {longest:.0f} m), names of network nodes"
    )
    airport = Airport(
        icao=icao,
        name=name,
        ref_lat=float(ref_lat),
        ref_lon=float(ref_lon),
        elevation_m=float(elevation),
        nodes=nodes,
        edges=edges,
        runways=runways,
        sources=[p.source for p in parts] + [derived_note],
    )
    check_airport(airport, label)
    return airport


def _merge_colocated(net: AirportParts, nodes: dict[str, Node], xy, label: str) -> AirportParts:
    """Nodes closer than MIN_SEPARATION_M are one place: each group becomes its first node (its stand,
    when it has one), with a warning; an edge between them disappears. Two stands at one place are refused."""
    pairs = colocated_pairs(list(nodes), xy)
    if not pairs:
        return net
    keeper: dict[str, str] = {}

    def root(i: str) -> str:
        while keeper.get(i, i) != i:
            i = keeper[i]
        return i

    for a, b, _ in pairs:
        ra, rb = root(a), root(b)
        if ra == rb:
            continue
        if nodes[ra].kind.is_stand and nodes[rb].kind.is_stand:
            raise InputError(
                f"{label}: stands {nodes[ra].name!r} (id {ra}) and {nodes[rb].name!r} (id {rb}) are at one place "
                f"(less than {MIN_SEPARATION_M * 100:g} cm apart); expected distinct stand positions"
            )
        if nodes[rb].kind.is_stand:
            ra, rb = rb, ra
        keeper[rb] = ra
    merged = {i: root(i) for i in keeper}
    warn_input(
        f"{label}: {len(merged)} node(s) at the same place as another (less than {MIN_SEPARATION_M * 100:g} cm "
        "apart) merged into it: " + ", ".join(f"{i} into {k}" for i, k in sorted(merged.items()))
    )
    for i in merged:
        del nodes[i]
        del xy[i]
    edges: dict[frozenset, Edge] = {}
    for e in net.edges:
        a, b = merged.get(e.a, e.a), merged.get(e.b, e.b)
        if a == b:
            continue
        key = frozenset((a, b))
        old = edges.get(key)
        if old is None:
            edges[key] = replace(e, a=a, b=b)
        elif old.one_way and (not e.one_way or (a, b) != (old.a, old.b)):
            edges[key] = replace(old, one_way=False)  # both directions now join the same two places

    def remap(ids):
        return {merged.get(i, i) for i in ids}

    net_nodes = {i: n for i, n in net.nodes.items() if i not in merged}
    for i, k in merged.items():
        if i in net.nodes and k not in net_nodes:  # a ramp start on a network node: now on the network
            net_nodes[k] = nodes[k]
    return replace(
        net,
        nodes=net_nodes,
        edges=list(edges.values()),
        runway_node_ids=remap(net.runway_node_ids),
        hold_short_ids=remap(net.hold_short_ids),
        active_zone_edges={frozenset(remap(z)) for z in net.active_zone_edges if len(remap(z)) == 2},
    )


def _pick_runways(parts: list[AirportParts]) -> list[Runway]:
    """OurAirports runways when given (they carry elevations and headings), else apt.dat rows 100."""
    for kind in ("runways", "apt.dat"):
        for p in parts:
            if p.kind == kind and p.runways:
                return list(p.runways)
    return []


def _free_id(node_id: str, taken) -> str:
    if node_id not in taken:
        return node_id
    k = 2
    while f"{node_id}.{k}" in taken:
        k += 1
    return f"{node_id}.{k}"


class _Centreline:
    """A runway's centreline segment in the local frame, for distances and along-track order."""

    def __init__(self, runway: Runway, frame: LocalFrame):
        self.runway = runway
        self.ends = runway_ends_xy(frame, runway)
        self.start = self.ends[0]
        self.length = float(np.linalg.norm(self.ends[1] - self.start))
        self.unit = (self.ends[1] - self.start) / self.length
        self.tolerance = (runway.width_m or DEFAULT_RUNWAY_WIDTH_M) / 2 + RUNWAY_MARGIN_M

    def along(self, p: np.ndarray) -> float:
        """Along-track position [m] from ends[0]."""
        return float(self.unit @ (p - self.start))

    def offset(self, p: np.ndarray) -> float:
        """Distance [m] from the centreline extended RUNWAY_OVERRUN_M beyond each end."""
        s = min(max(self.along(p), -RUNWAY_OVERRUN_M), self.length + RUNWAY_OVERRUN_M)
        return float(np.linalg.norm(p - (self.start + s * self.unit)))


def _runway_members(runway_ids, xy, lines) -> dict[str, list[str]]:
    """Runway name -> ids of the network's runway nodes on it (several runways share a crossing node)."""
    members: dict[str, list[str]] = defaultdict(list)
    for i in runway_ids:
        for line in lines:
            if line.offset(xy[i]) <= line.tolerance:
                members[line.runway.name].append(i)
    return members


def _label_runway_edge(edge: Edge, members, lines, xy) -> Edge:
    """An edge joining two nodes of one runway gets that runway's name (the nearest centreline wins)."""
    shared = [ln for ln in lines if edge.a in members[ln.runway.name] and edge.b in members[ln.runway.name]]
    if not shared:
        return edge
    middle = (xy[edge.a] + xy[edge.b]) / 2
    best = min(shared, key=lambda ln: ln.offset(middle))
    return replace(edge, runway=best.runway.name, width_m=edge.width_m or best.runway.width_m)


def _runway_chains(edges: list[Edge], members, lines, xy) -> list[Edge]:
    """Derived runway edges between consecutive runway nodes along each runway that no edge joins."""
    joined = {frozenset((e.a, e.b)) for e in edges}
    made = []
    for line in lines:
        rw = line.runway
        order = sorted(members[rw.name], key=lambda i: line.along(xy[i]))
        for a, b in zip(order, order[1:]):
            if frozenset((a, b)) not in joined:
                made.append(Edge(a, b, rw.name, rw.width_m, runway=rw.name, derived=True))
                joined.add(frozenset((a, b)))
    return made


def _hold_shorts(nodes: dict[str, Node], edges: list[Edge], net: AirportParts) -> dict[str, bool]:
    """Hold-short node id -> derived?; the source's own hold points, then derived ones."""
    holds = {i: False for i in net.hold_short_ids if nodes[i].kind == NodeKind.INTERSECTION}
    is_runway = {i for i, n in nodes.items() if n.kind == NodeKind.RUNWAY}
    zone = net.active_zone_edges
    if zone:
        inside, outside = set(), set()
        for e in edges:
            (inside if frozenset((e.a, e.b)) in zone else outside).update((e.a, e.b))
        for i in (inside & outside) - is_runway:
            holds.setdefault(i, True)
    for e in edges:
        if frozenset((e.a, e.b)) in zone or (e.a in is_runway) == (e.b in is_runway):
            continue
        taxi = e.b if e.a in is_runway else e.a
        if nodes[taxi].kind == NodeKind.INTERSECTION:
            holds.setdefault(taxi, True)
    return {i: holds[i] for i in nodes if i in holds}


def _join_ramp_starts(ramp_ids: list[str], nodes: dict[str, Node], xy) -> list[Edge]:
    """One derived edge from each ramp start to the nearest intersection node [m]."""
    candidates = [i for i, n in nodes.items() if n.kind == NodeKind.INTERSECTION]
    if not ramp_ids:
        return []
    if not candidates:
        raise InputError("the taxi network has no intersection node to join the ramp starts to")
    points = np.array([xy[i] for i in candidates])
    links = []
    for r in ramp_ids:
        nearest = candidates[int(np.argmin(np.sum((points - xy[r]) ** 2, axis=1)))]
        links.append(Edge(r, nearest, "", derived=True))
    return links


def name_nodes(nodes: dict[str, Node], edges: list[Edge], members, lines, xy, end_nodes) -> dict[str, str]:
    """A unique, typeable name for every node.

    - a name the source gives (stands; apt.dat 1201 nodes) is kept unchanged when no other node's
      source name is the same; stands that share a name get "#id" appended, network nodes that share
      one (apt.dat leftovers such as "_stop") are named as below instead;
    - a runway node nearest a runway end is "RWY 28" (the goal for a departure from 28);
    - other runway nodes are "RWY 10/28 B2" (the runway and the taxiways that meet it there);
    - hold-short nodes are "HS 10/28 B2" (the runway held short of and the taxiway);
    - intersections are their taxiways joined by "/" ("A/B", or "B" along a taxiway).
    A made name that another node's name already has gets "#id" appended. Names may equal node ids:
    a place lookup takes the name first and reads "id:NNN" as an id (taxitest.airport.lookup).
    """
    source_count: dict[str, int] = defaultdict(int)
    for n in nodes.values():
        if n.name:
            source_count[_fold(n.name)] += 1
    kept: dict[str, str] = {}
    for i, n in nodes.items():
        if n.name and (source_count[_fold(n.name)] == 1 or n.kind.is_stand):
            kept[i] = n.name if source_count[_fold(n.name)] == 1 else f"{n.name}#{i}"

    made = {i: b for i, b in _made_names(nodes, edges, members, lines, xy, end_nodes).items() if i not in kept}
    taken = {_fold(k) for k in kept.values()}
    count: dict[str, int] = defaultdict(int)
    for b in made.values():
        count[_fold(b)] += 1
    names = {}
    for i in nodes:
        if i in kept:
            names[i] = kept[i]
        else:
            b = made[i]
            names[i] = f"{b}#{i}" if count[_fold(b)] > 1 or _fold(b) in taken else b
    return names


def _made_names(nodes: dict[str, Node], edges: list[Edge], members, lines, xy, end_nodes) -> dict[str, str]:
    """The names name_nodes makes for nodes without a usable source name (before "#id" is added)."""
    taxiways: dict[str, set[str]] = defaultdict(set)
    pushbacks: dict[str, set[str]] = defaultdict(set)
    toward_runway: dict[str, set[str]] = defaultdict(set)
    kinds = {i: n.kind for i, n in nodes.items()}
    for e in edges:
        if e.derived or e.runway or not e.taxiway:
            continue
        (pushbacks if e.pushback else taxiways)[e.a].add(e.taxiway)
        (pushbacks if e.pushback else taxiways)[e.b].add(e.taxiway)
        for here, there in ((e.a, e.b), (e.b, e.a)):
            if kinds[here] == NodeKind.HOLD_SHORT and kinds[there] == NodeKind.RUNWAY:
                toward_runway[here].add(e.taxiway)
    runway_of = defaultdict(list)
    for rw_name, ids in members.items():
        for i in ids:
            runway_of[i].append(rw_name)

    base: dict[str, str] = {}
    for i, n in nodes.items():
        ways = "/".join(sorted(taxiways[i]))
        if not ways and pushbacks[i]:
            ways = "/".join(sorted(pushbacks[i])) + " pushback"
        if n.kind.is_stand:
            base[i] = f"Stand {i}"
        elif n.kind == NodeKind.RUNWAY:
            base[i] = " ".join(filter(None, ["RWY", " ".join(sorted(runway_of[i])), ways]))
        elif n.kind == NodeKind.HOLD_SHORT:
            near = min(lines, key=lambda ln: ln.offset(xy[i])).runway.name if lines else ""
            base[i] = " ".join(filter(None, ["HS", near, "/".join(sorted(toward_runway[i])) or ways]))
        else:
            base[i] = ways or "TWY"
    for i, ident in end_nodes.items():
        base[i] = f"RWY {ident}"
    return base
