"""Airport model, importers for real airport formats, and the project's own airport files."""

from taxitest.airport.model import Airport, Edge, Node, NodeKind, Runway, RunwayEnd

__all__ = ["Airport", "Edge", "Node", "NodeKind", "Runway", "RunwayEnd"]
