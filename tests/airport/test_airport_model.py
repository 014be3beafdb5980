"""The airport model's local geometry: along- and cross-track coordinates of a point on an edge."""

import numpy as np
import pytest

from taxitest.airport.model import Airport, Edge, Node


def _airport():
    # two nodes 0.001° of latitude apart (≈ 111 m), the edge running north from a to b
    nodes = {"a": Node("a", "A", 40.0, -86.0), "b": Node("b", "B", 40.001, -86.0)}
    return Airport("TEST", "test", 40.0, -86.0, 180.0, nodes, [Edge("a", "b", "A")])


def test_along_and_cross_track_of_a_point():
    airport = _airport()
    edge = airport.edges[0]
    length = airport.edge_length(edge)
    assert length == pytest.approx(111.0, rel=0.01)
    a = airport.xy("a")
    # 30 m along the edge and 5 m to its left (west, since the edge runs north)
    s, d = airport.track_coordinates(edge, a + np.array([-5.0, 30.0]))
    assert s == pytest.approx(30.0, abs=0.05) and d == pytest.approx(5.0, abs=0.05)
    s, d = airport.track_coordinates(edge, airport.xy("b") + np.array([2.0, 0.0]))
    assert s == pytest.approx(length, abs=1e-6) and d == pytest.approx(-2.0, abs=1e-6)
