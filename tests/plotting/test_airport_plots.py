"""The three airport figures are written as readable PNGs for a tiny airport."""

import matplotlib.image as mpimg

from taxitest.airport.model import Airport, Edge, Node
from taxitest.frames import LocalFrame
from taxitest.plotting import airport_plots
from taxitest.routing import RoutePlanner


def _airport() -> Airport:
    frame = LocalFrame(40.0, -86.0)
    pts = {"S": (0, 0), "A": (100, 0), "G": (30, 40), "B": (160, 40), "C": (120, 100)}
    nodes = {}
    for i, (x, y) in pts.items():
        lat, lon = frame.to_geodetic(x, y)
        nodes[i] = Node(i, i, float(lat), float(lon))
    edges = [Edge(a, b) for a, b in [("S", "A"), ("A", "G"), ("A", "B"), ("B", "C"), ("C", "G")]]
    return Airport("TEST", "Test", 40.0, -86.0, 0.0, nodes=nodes, edges=edges)


def test_figures_are_written(tmp_path):
    ap = _airport()
    planner = RoutePlanner(ap, 12.0, 120.0)
    route = planner.plan("S", "G")
    files = [
        airport_plots.save_undirected_graph_plot(ap, tmp_path / "graph.png"),
        airport_plots.save_turn_graph_plot(ap, planner.graph, tmp_path / "turn.png"),
        airport_plots.save_route_plot(ap, route, tmp_path / "route.png"),
    ]
    for f in files:
        img = mpimg.imread(f)
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert img[..., :3].std() > 0.01  # something is drawn


def test_turn_graph_positions_sit_beside_their_edge():
    ap = _airport()
    planner = RoutePlanner(ap, 12.0, 120.0)
    pos = airport_plots.turn_graph_positions(ap, planner.graph, offset_m=4.0)
    # S→A runs east, so its dot is 4 m south (right of travel) of the midpoint; A→S 4 m north.
    assert abs(pos[("S", "A")][1] + 4.0) < 1e-6 and abs(pos[("A", "S")][1] - 4.0) < 1e-6
