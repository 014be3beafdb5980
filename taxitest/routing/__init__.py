"""Turn-feasible routing: the directed graph of allowed moves and Dijkstra on it.

The names below are imported when first used (PEP 562), so that a run whose route comes from the route
cache (taxitest.routing.route_cache) imports neither the planner nor networkx.
"""

from importlib import import_module

_WHERE = {
    "Manoeuvre": "route", "Place": "route", "Route": "route",
    "RoutePlanner": "planner", "plan_route": "planner",
    "route_violations": "route_check", "turn_angles": "route_check",
    "build_turn_graph": "turn_graph", "directed_edges": "turn_graph",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_WHERE[name]}"), name)


def __dir__():
    return __all__
