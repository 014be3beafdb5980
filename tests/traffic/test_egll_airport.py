"""The committed EGLL airport file is what the importer makes from the FlightGear groundnet now."""

import pytest

from taxitest.airport import load_airport
from taxitest.airport.loading import import_airport

from prerequisites import shared_path

pytestmark = [pytest.mark.shared, pytest.mark.filterwarnings("ignore:.*no runway data")]


def test_egll_has_the_nodes_and_edges_the_importer_makes_from_its_groundnet():
    source = shared_path("data", "airports", "large", "EGLL.groundnet.FGMEMBERS-SCENERY-Airports.xml")
    fresh = import_airport([str(source)], icao="EGLL", name="London Heathrow")
    committed = load_airport("EGLL")
    assert committed.name == "London Heathrow" and committed.elevation_m == pytest.approx(83 * 0.3048)
    assert (committed.ref_lat, committed.ref_lon) == (51.4706, -0.46194)  # airportsdata's reference point
    assert set(committed.nodes) == set(fresh.nodes)
    for node_id, node in fresh.nodes.items():
        got = committed.nodes[node_id]
        assert (got.name, got.kind) == (node.name, node.kind)
        assert got.lat == pytest.approx(node.lat, abs=1e-9) and got.lon == pytest.approx(node.lon, abs=1e-9)
    edges = lambda a: sorted((e.a, e.b, e.taxiway, e.pushback, e.one_way) for e in a.edges)  # noqa: E731
    assert edges(committed) == edges(fresh)
    assert len(committed.nodes) == 1020 and len(committed.edges) == 1077 and len(committed.stands()) == 271
