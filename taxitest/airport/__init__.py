"""Airport model, importers for real airport formats, and the project's own airport files.

load_airport("KLAF") reads airports/KLAF.geojson; load_airport(path) reads a .geojson, or imports
a groundnet .xml or an apt.dat on the fly. import_airport(paths) combines several source files.
"""

from taxitest.airport.model import Airport, Edge, Node, NodeKind, Runway, RunwayEnd


def load_airport(spec: str) -> Airport:
    """An airport by name under airports/ or by path (see taxitest.airport.loading.load_airport)."""
    from taxitest.airport.loading import load_airport as load

    return load(spec)


__all__ = ["Airport", "Edge", "Node", "NodeKind", "Runway", "RunwayEnd", "load_airport"]
