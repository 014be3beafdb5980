"""The importers on the real files under ../shared/data/airports (skipped when that folder is absent, failed
under CI)."""

import networkx as nx
import numpy as np
import pytest

from taxitest.airport.geojson_file import geojson_text
from taxitest.airport.loading import import_airport, load_airport
from taxitest.airport.lookup import find_place
from taxitest.airport.model import NodeKind, fold_name
from taxitest.errors import InputError, InputWarning
from taxitest.resources import bundled_folder
from taxitest.routing import RoutePlanner

pytestmark = pytest.mark.shared

KLAF_SOURCES = (
    "klaf/KLAF.groundnet.FGMEMBERS-SCENERY-Airports.xml",
    "klaf/ourairports_KLAF_runways.csv",
    "klaf/KLAF.apt.dat.InfiniteFlightAirportEditing",
    "klaf/airportsdata_KLAF.csv",
)


@pytest.fixture
def klaf(shared):
    return import_airport([shared / f for f in KLAF_SOURCES])


def kinds(airport):
    counts = {}
    for n in airport.nodes.values():
        counts[n.kind] = counts.get(n.kind, 0) + 1
    return counts


def test_klaf_counts(klaf):
    # groundnet: 8 parkings + 105 taxi nodes, 4 of them without arcs; apt.dat: 50 ramp starts
    assert len(klaf.nodes) == 8 + 105 - 4 + 50 == 159
    # 224 arcs = 112 two-way pairs; + 10 runway edges along the centrelines + 50 ramp-start links
    assert len(klaf.edges) == 112 + 10 + 50 == 172
    assert sum(e.one_way for e in klaf.edges) == 0 and sum(e.pushback for e in klaf.edges) == 16
    assert [r.name for r in klaf.runways] == ["05/23", "10/28"]
    assert kinds(klaf) == {
        NodeKind.GATE: 8, NodeKind.HANGAR: 31, NodeKind.PARKING: 19,
        NodeKind.RUNWAY: 12, NodeKind.HOLD_SHORT: 14, NodeKind.INTERSECTION: 75,
    }
    assert (klaf.ref_lat, klaf.ref_lon) == (40.412304, -86.936898)
    assert klaf.elevation_m == pytest.approx(605.8 * 0.3048)


def test_klaf_named_hangars_and_runway_ends_are_addressable(klaf):
    for name in ("Purdue University Hangar 1", "FBO Purdue Aviation 01", "Hangar 05", "Purdue_FBO"):
        assert klaf.find_node(name).kind.is_stand
    assert klaf.find_node("hangar 05").heading_deg == pytest.approx(188.80)
    ends = {ident: klaf.find_node(f"RWY {ident}") for ident in ("05", "23", "10", "28")}
    assert {i: n.id for i, n in ends.items()} == {"05": "14", "23": "8", "10": "17", "28": "18"}
    for ident, node in ends.items():
        end = find_place(klaf, f"RWY {ident}").runway_end
        x, y = klaf.frame.to_local(end.lat, end.lon)
        assert np.hypot(*(klaf.xy(node.id) - [x, y])) < 150.0  # the network reaches each runway end
    assert klaf.find_node("HS 10/28 C4").kind == NodeKind.HOLD_SHORT


def test_klaf_names_are_unique_and_every_node_is_found_by_name(klaf):
    folded = [fold_name(n.name) for n in klaf.nodes.values()]
    assert len(set(folded)) == len(folded)
    for node in klaf.nodes.values():
        assert klaf.find_node(node.name) is node
        assert klaf.find_node(f"id:{node.id}") is node


def test_klaf_runway_nodes_lie_on_the_centrelines_and_the_network_is_connected(klaf):
    for edge in klaf.edges:
        if edge.runway:
            rw = klaf.runway_named(edge.runway)
            a, b = klaf.runway_xy(rw)
            t = (b - a) / np.linalg.norm(b - a)
            for end in (edge.a, edge.b):
                r = klaf.xy(end) - a
                assert abs(t[0] * r[1] - t[1] * r[0]) < 3.5  # the groundnet's runway nodes: within 3.4 m
    graph = nx.Graph([(e.a, e.b) for e in klaf.edges])
    assert set(graph) == set(klaf.nodes) and nx.is_connected(graph)
    links = [klaf.edge_length(e) for e in klaf.edges if e.derived and not e.runway]
    assert len(links) == 50 and max(links) < 75.0


def test_committed_klaf_file_is_what_the_importer_makes_now(klaf):
    committed = bundled_folder("airports") / "KLAF.geojson"
    assert committed.read_text(encoding="utf-8") == geojson_text(klaf)
    assert load_airport("KLAF").nodes == klaf.nodes


def test_kirk_sample_network(shared):
    kirk = load_airport(str(shared / "KIRK.sample_taxi_network.apt.dat"))
    assert (kirk.icao, len(kirk.nodes), len(kirk.edges), len(kirk.runways)) == ("KIRK", 28, 30, 2)
    on_runway = {}
    for e in kirk.edges:
        if e.runway:
            on_runway[e.runway] = on_runway.get(e.runway, 0) + 1
    assert on_runway == {"18/36": 6, "09/27": 1}
    assert kinds(kirk)[NodeKind.RUNWAY] == 9
    assert {kirk.find_node(n).id for n in ("RWY 18", "RWY 36", "RWY 09", "RWY 27")} == {"20", "22", "19", "18"}
    assert sorted(n.id for n in kirk.nodes_of_kind(NodeKind.HOLD_SHORT)) == ["10", "12", "21"]  # 1204 zone entries


def test_kord_groundnet_loads(shared):
    with pytest.warns(InputWarning) as caught:
        kord = load_airport(str(shared / "large" / "KORD.groundnet.terrasync-main.xml"))
    messages = [str(w.message) for w in caught]
    assert any("no runway data" in m and "--runways FILE" in m for m in messages)
    # 9 taxi nodes lie exactly on another one without an arc between them: one place each
    (merged,) = [m for m in messages if "merged" in m]
    assert "9 node(s) at the same place" in merged and "1040 into 742" in merged
    assert "236 parkings, 1415 taxi nodes, 3256 arcs" in kord.sources[0]
    assert len(kord.nodes) == 236 + 1415 - 9
    # every arc kept, pairs merged; 7 pairs ran twice between the merged places and are one edge now
    assert sum(1 if e.one_way else 2 for e in kord.edges) == 3256 - 2 * 7
    assert nx.is_connected(nx.Graph([(e.a, e.b) for e in kord.edges]))
    assert len(kord.stands()) == 236
    folded = [fold_name(n.name) for n in kord.nodes.values()]
    assert len(set(folded)) == len(folded)


def test_egll_numeric_gate_names_are_kept_and_win_over_ids(shared):
    with pytest.warns(InputWarning, match="no runway data"):
        egll = load_airport(str(shared / "large" / "EGLL.groundnet.FGMEMBERS-SCENERY-Airports.xml"))
    assert (egll.nodes["0"].name, egll.nodes["0"].kind) == ("103", NodeKind.GATE)  # not "103#0"
    assert egll.nodes["103"].name == "357"  # the parking with index 103 is gate 357
    with pytest.warns(InputWarning) as caught:
        route = RoutePlanner(egll, 25.0, 120.0).plan("103", "357")
    assert [str(w.message) for w in caught] == [
        "EGLL: '103' is taken as stand '103' (id 0); for stand '357' (id 103) write 'id:103'",
        "EGLL: '357' is taken as stand '357' (id 103); for node 'T#357' (id 357) write 'id:357'",
    ]
    assert route.nodes[0] == "0" and route.names[0] == "103"
    assert route.nodes[-1] == "103" and route.names[-1] == "357"  # gate 357, not the taxi node whose id is 357
    with pytest.raises(InputError, match=r"EGLL: no runway end '28L': this airport has no runway data; import it"):
        egll.find_node("28L")
    # 242 of the 271 parkings keep their names; the 29 called "Maintenance_Area" are told apart by id
    renamed = sorted(n.name for n in egll.stands() if "#" in n.name)
    assert renamed == [f"Maintenance_Area#{i}" for i in range(242, 271)]


def test_kirk_node_9_is_not_runway_end_09(shared):
    kirk = load_airport(str(shared / "KIRK.sample_taxi_network.apt.dat"))
    assert kirk.nodes["9"].name == "D_stop"  # its 1201 name, the only one used once
    with pytest.warns(InputWarning, match=r"KIRK: '9' is taken as node 'D_stop' \(id 9\); for runway end 09 write"):
        route = RoutePlanner(kirk, 12.0, 120.0).plan("9", "RWY 18")
    assert route.nodes[0] == "9" and route.nodes[-1] == "20"
    assert find_place(kirk, "09").node.id == "19"


@pytest.mark.parametrize("runways", ["klaf/ourairports_KLAF_runways.csv",
                                     "klaf/KLAF.apt.dat.InfiniteFlightAirportEditing"])
def test_klaf_groundnet_with_runways_flag_matches_the_full_import(shared, klaf, runways):
    net = import_airport([shared / KLAF_SOURCES[0]], runways=shared / runways)
    assert [r.name for r in net.runways] == ["05/23", "10/28"]
    assert {e.ident: e.node for r in net.runways for e in r.ends} == {"05": "14", "23": "8", "10": "17", "28": "18"}
    for i, node in net.nodes.items():  # the network's nodes: the same names and kinds as the full import
        assert (node.name, node.kind) == (klaf.nodes[i].name, klaf.nodes[i].kind)
    full, alone = RoutePlanner(klaf, 12.0, 120.0), RoutePlanner(net, 12.0, 120.0)
    for a, b in (("Main_Term", "RWY 28"), ("RWY 10", "Purdue_Tran")):
        assert alone.plan(a, b).nodes == full.plan(a, b).nodes
