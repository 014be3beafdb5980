"""Turn-feasible routing: the directed graph of allowed moves and Dijkstra on it."""

from taxitest.routing.planner import Place, Route, RoutePlanner, plan_route
from taxitest.routing.route_check import route_violations, turn_angles
from taxitest.routing.turn_graph import build_turn_graph, directed_edges

__all__ = [
    "Place", "Route", "RoutePlanner", "plan_route", "route_violations", "turn_angles",
    "build_turn_graph", "directed_edges",
]
