"""The turn-feasible directed graph (DESIGN.md "Routing with turn limits").

A node is a directed edge (u, v) of the taxi network, "at v, arrived from u". The move
(u → v) → (v → w) is an arc when
  - w ≠ u (no U-turn), the edge v → w may be used in that direction (one-way edges),
  - the heading change Δψ at v is at most max_turn, and
  - the fillet of radius q fits: it takes q·tan(Δψ/2) from the end of leg u → v and from the start
    of leg v → w, and a leg shared by two fillets must hold both tangent lengths.

The shared-leg rule makes a move's feasibility depend on the move before it. It is handled exactly:
a directed edge whose largest entering and leaving tangent lengths could together exceed its length
(a "tight" edge, rare on real networks) is split into one node per way of entering it, (v, w, u)
"on v → w, entered from u" (u = None: the route starts at v), which knows how much of the leg the
entering fillet already took. Every other directed edge stays the single node (v, w). So every
path of the graph is a route whose fillets all fit (build_reference accepts it) and every such
route is a path of the graph.

Arc weight = length of the edge moved onto [m]. Arc attribute "runway": the runway the entered
edge runs along (None for taxiways and runway crossings), so a query can leave other runways out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from taxitest.airport.model import Airport
from taxitest.frames import wrap_angle
from taxitest.reference import LENGTH_EPS

if TYPE_CHECKING:
    import networkx as nx

ALONG_RUNWAY_DEG = 30.0  # a runway edge within this angle of the runway's axis runs along it (else crosses)


@dataclass(frozen=True)
class DirectedEdges:
    """The taxi network's directed edges as arrays (index e), with per-node ids and positions."""

    ids: list[str]  # node index -> node id
    xy: np.ndarray  # (N, 2) node positions [m]
    frm: np.ndarray  # (E,) node index of the tail
    to: np.ndarray  # (E,) node index of the head
    length: np.ndarray  # (E,) [m]
    theta: np.ndarray  # (E,) direction of travel [rad]
    runway: list[str | None]  # (E,) the runway the edge runs along, else None


@dataclass(frozen=True)
class Moves:
    """Individually feasible moves e → f (at the node to[e] == frm[f]) with their turn and tangent length."""

    e: np.ndarray
    f: np.ndarray
    turn: np.ndarray  # |Δψ| [rad]
    tangent: np.ndarray  # q·tan(|Δψ|/2) [m]


def directed_edges(airport: Airport) -> DirectedEdges:
    """Both directions of every two-way edge, one of each one-way edge; duplicates and loops dropped."""
    ids = list(airport.nodes)
    index = {i: k for k, i in enumerate(ids)}
    xy = np.array([airport.xy(i) for i in ids], dtype=float).reshape(-1, 2)
    axes = _runway_axes(airport)
    seen: dict[tuple[int, int], None] = {}
    frm, to, rws = [], [], []
    for edge in airport.edges:
        a, b = index[edge.a], index[edge.b]
        if a == b:
            continue
        pairs = ((a, b),) if edge.one_way else ((a, b), (b, a))
        for p in pairs:
            if p not in seen:
                seen[p] = None
                frm.append(p[0])
                to.append(p[1])
                rws.append(edge.runway)
    frm_a, to_a = np.array(frm, dtype=np.int64), np.array(to, dtype=np.int64)
    d = xy[to_a] - xy[frm_a]
    length = np.hypot(d[:, 0], d[:, 1])
    theta = np.arctan2(d[:, 1], d[:, 0])
    along = [_along(r, t, axes) for r, t in zip(rws, theta)]
    return DirectedEdges(ids, xy, frm_a, to_a, length, theta, along)


def _runway_axes(airport: Airport) -> dict[str, float]:
    """Runway name -> axis direction [rad] (either way) in the local frame."""
    axes = {}
    for rw in airport.runways:
        a, b = airport.runway_xy(rw)
        axes[rw.name] = math.atan2(b[1] - a[1], b[0] - a[0])
    return axes


def _along(runway: str | None, theta: float, axes: dict[str, float]) -> str | None:
    if runway is None:
        return None
    axis = axes.get(runway)
    if axis is None:
        return runway
    off = abs(math.remainder(theta - axis, math.pi))  # 0 along either way, π/2 across
    return runway if off <= math.radians(ALONG_RUNWAY_DEG) else None


def feasible_moves(net: DirectedEdges, turn_radius_m: float, max_turn_deg: float) -> Moves:
    """Every move e → f that is feasible on its own: no U-turn, Δψ ≤ max turn, tangent ≤ both legs."""
    n_nodes = len(net.ids)
    order = np.argsort(net.frm, kind="stable")
    out_start = np.searchsorted(net.frm[order], np.arange(n_nodes))
    out_deg = np.bincount(net.frm, minlength=n_nodes)
    counts = out_deg[net.to]
    e = np.repeat(np.arange(len(net.frm)), counts)
    within = np.arange(len(e)) - np.repeat(np.cumsum(counts) - counts, counts)
    f = order[out_start[net.to[e]] + within]
    turn = np.abs(wrap_angle(net.theta[f] - net.theta[e]))
    tangent = turn_radius_m * np.tan(np.minimum(turn, np.pi - 1e-12) / 2)
    ok = (
        (net.to[f] != net.frm[e])
        & (turn <= math.radians(max_turn_deg) + 1e-12)
        & (tangent <= net.length[e] + LENGTH_EPS)
        & (tangent <= net.length[f] + LENGTH_EPS)
    )
    return Moves(e[ok], f[ok], turn[ok], tangent[ok])


def tight_edges(net: DirectedEdges, moves: Moves) -> np.ndarray:
    """(E,) bool: edges whose largest entering plus largest leaving tangent length exceed their length."""
    enter = np.zeros(len(net.frm))
    leave = np.zeros(len(net.frm))
    np.maximum.at(enter, moves.f, moves.tangent)
    np.maximum.at(leave, moves.e, moves.tangent)
    return enter + leave > net.length + LENGTH_EPS


def build_turn_graph(
    airport: Airport,
    turn_radius_m: float,
    max_turn_deg: float,
    *,
    allow_runways: set[str] | None = None,
    terminals: bool = False,
    net: DirectedEdges | None = None,
) -> nx.DiGraph:
    """The turn-feasible directed graph of an airport for turn radius q [m] and max heading change [deg].

    allow_runways: None keeps every runway edge (arcs onto one carry its name in "runway", for
    queries to filter); a set keeps only the edges along those runways (crossings always stay).
    terminals: also add ("start", n) → first edges and last edges → ("end", n) for every airport
    node n (weights: first edge's length, 0), so one Dijkstra query joins two airport nodes.
    Graph attributes: turn_radius_m, max_turn_deg, tight_edges (number split by entry).
    Node attribute "edge": the (u, v) ids of the directed edge, and "via" (entering node id or None)
    on split nodes. net: directed_edges(airport) when the caller has it already.
    """
    import networkx as nx  # here, not above: route_check and directed_edges need no graph library

    net = directed_edges(airport) if net is None else net
    moves = feasible_moves(net, turn_radius_m, max_turn_deg)
    tight = tight_edges(net, moves)
    ids, frm, to = net.ids, net.frm, net.to
    if allow_runways is None:
        keep = np.ones(len(frm), dtype=bool)
    else:
        keep = np.array([r is None or r in allow_runways for r in net.runway], dtype=bool)

    def plain(k: int):
        return (ids[frm[k]], ids[to[k]])

    graph = nx.DiGraph(turn_radius_m=float(turn_radius_m), max_turn_deg=float(max_turn_deg),
                       tight_edges=int(tight.sum()))
    graph.add_nodes_from((plain(k), {"edge": plain(k)}) for k in np.flatnonzero(keep & ~tight))
    m_ok = keep[moves.e] & keep[moves.f]
    me, mf, mt, mturn = moves.e[m_ok], moves.f[m_ok], moves.tangent[m_ok], np.degrees(moves.turn[m_ok])

    def target(j: int):
        f = mf[j]
        return (ids[frm[f]], ids[to[f]], ids[frm[me[j]]]) if tight[f] else plain(f)

    # Arcs out of plain nodes, built from Python lists (per-element numpy indexing is slow).
    j_plain = np.flatnonzero(~tight[me])
    tail_ids = [ids[k] for k in frm.tolist()]
    head_ids = [ids[k] for k in to.tolist()]
    tight_l, length_l = tight.tolist(), net.length.tolist()
    arcs = [
        ((tail_ids[e], head_ids[e]),
         (tail_ids[f], head_ids[f], tail_ids[e]) if tight_l[f] else (tail_ids[f], head_ids[f]),
         {"weight": length_l[f], "turn_deg": turn, "runway": net.runway[f]})
        for e, f, turn in zip(me[j_plain].tolist(), mf[j_plain].tolist(), mturn[j_plain].tolist())
    ]
    # Split nodes of tight edges: one per entry (each move into the edge, and the route's start).
    by_e: dict[int, list[int]] = {}
    for j in np.flatnonzero(tight[me]):
        by_e.setdefault(int(me[j]), []).append(int(j))
    entries: dict[int, list[tuple[str | None, float]]] = {int(k): [(None, 0.0)] for k in np.flatnonzero(tight & keep)}
    for j in np.flatnonzero(tight[mf]):
        entries[int(mf[j])].append((ids[frm[me[j]]], float(mt[j])))
    for k, ways in entries.items():
        u, v = plain(k)
        for via, used in ways:
            graph.add_node((u, v, via), edge=(u, v), via=via)
            for j in by_e.get(k, ()):
                if used + mt[j] <= net.length[k] + LENGTH_EPS:
                    f = mf[j]
                    arcs.append(((u, v, via), target(j), {"weight": float(net.length[f]),
                                                         "turn_deg": float(mturn[j]), "runway": net.runway[f]}))
    graph.add_edges_from(arcs)
    if terminals:
        _add_terminals(graph, net, keep, tight)
    return graph


def _add_terminals(graph: nx.DiGraph, net: DirectedEdges, keep: np.ndarray, tight: np.ndarray) -> None:
    ids = net.ids
    arcs = []
    for k in np.flatnonzero(keep):
        u, v = ids[net.frm[k]], ids[net.to[k]]
        first = (u, v, None) if tight[k] else (u, v)
        arcs.append((("start", u), first, {"weight": float(net.length[k]), "turn_deg": 0.0, "runway": net.runway[k]}))
    for node, data in graph.nodes(data=True):
        edge = data.get("edge")
        if edge is not None:
            arcs.append((node, ("end", edge[1]), {"weight": 0.0, "turn_deg": 0.0, "runway": None}))
    graph.add_edges_from(arcs)
