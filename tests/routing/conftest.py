"""Tiny airports built from local coordinates [m], for routing tests."""

import pytest

from taxitest.airport.model import Airport, Edge, Node, NodeKind, Runway, RunwayEnd
from taxitest.frames import LocalFrame

REF = (40.0, -86.0)


def airport_from_xy(points, edges, runways=(), kinds=None, names=None) -> Airport:
    """points: {id: (x, y)} [m]; edges: (a, b) or (a, b, dict of Edge fields); runways: (name, xy_a, xy_b)."""
    frame = LocalFrame(*REF)
    kinds, names = kinds or {}, names or {}
    nodes = {}
    for i, (x, y) in points.items():
        lat, lon = frame.to_geodetic(x, y)
        nodes[i] = Node(i, names.get(i, i), float(lat), float(lon), kinds.get(i, NodeKind.INTERSECTION))
    edge_list = [Edge(e[0], e[1], **(e[2] if len(e) > 2 else {})) for e in edges]
    rws = []
    for name, pa, pb in runways:
        ends = []
        for ident, (x, y) in zip(name.split("/"), (pa, pb)):
            lat, lon = frame.to_geodetic(x, y)
            ends.append(RunwayEnd(ident, float(lat), float(lon)))
        rws.append(Runway(name, 30.0, tuple(ends)))
    return Airport("TEST", "Test field", *REF, 0.0, nodes=nodes, edges=edge_list, runways=rws)


@pytest.fixture
def make_airport():
    return airport_from_xy


@pytest.fixture
def sharp_turn_airport():
    """S→A→G is the shortest path (181 m) but turns 150° at A; S→A→B→C→G (352 m) turns at most 90°."""
    pts = {"S": (0, 0), "A": (100, 0), "G": (30, 40), "B": (160, 40), "C": (120, 100)}
    return airport_from_xy(pts, [("S", "A"), ("A", "G"), ("A", "B"), ("B", "C"), ("C", "G")])


@pytest.fixture
def runway_airport():
    """Runway 09/27 along y = 0 from x = 0 to 1000 with nodes every 250 m; a hangar P north of the
    middle joined to the runway at M (x = 500) through J; a parallel taxiway at y = 150 from J that
    reaches the runway ends from just beyond them (W, E)."""
    pts = {
        "R0": (0, 0), "R1": (250, 0), "M": (500, 0), "R3": (750, 0), "R4": (1000, 0),
        "P": (500, 250), "J": (500, 150), "W": (-30, 150), "E": (1030, 150),
    }
    rw = {"runway": "09/27"}
    edges = [("R0", "R1", rw), ("R1", "M", rw), ("M", "R3", rw), ("R3", "R4", rw),
             ("P", "J"), ("J", "M"), ("J", "W"), ("W", "R0"), ("J", "E"), ("E", "R4")]
    names = {"R0": "RWY 09", "R4": "RWY 27", "P": "Hangar 1"}
    return airport_from_xy(pts, edges, runways=[("09/27", (0, 0), (1000, 0))],
                           kinds={"P": NodeKind.HANGAR}, names=names)
