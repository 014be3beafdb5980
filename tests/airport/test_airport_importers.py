"""Importers and the combiner on tiny hand-written files with known answers."""

import math

import pytest

from taxitest.airport.apt_dat import read_apt_dat, runway_ident
from taxitest.airport.groundnet import parse_coordinate, read_groundnet
from taxitest.airport.loading import import_airport, load_airport
from taxitest.airport.model import NodeKind
from taxitest.airport.ourairports import read_ourairports_runways
from taxitest.errors import InputError


def test_groundnet_coordinates_are_degrees_and_decimal_minutes():
    assert parse_coordinate("N40 24.944785", "lat") == pytest.approx(40 + 24.944785 / 60, abs=1e-12)
    assert parse_coordinate("W86 55.751365", "lon") == pytest.approx(-(86 + 55.751365 / 60), abs=1e-12)
    assert parse_coordinate("S33 30.0", "lat") == -33.5
    assert parse_coordinate("-86.5", "lon") == -86.5
    for bad, axis in (("E40 1.0", "lat"), ("N40 61.0", "lat"), ("N40", "lat"), ("x", "lon")):
        with pytest.raises(ValueError):
            parse_coordinate(bad, axis)


def test_groundnet_arcs_pair_into_two_way_edges_and_keep_one_way(sources):
    parts = read_groundnet(sources.groundnet)
    pairs = {frozenset((e.a, e.b)): e for e in parts.edges}
    assert set(pairs) == {frozenset(p) for p in (("0", "2"), ("2", "3"), ("3", "4"), ("4", "6"), ("4", "5"))}
    one_way = pairs[frozenset(("4", "6"))]
    assert one_way.one_way and (one_way.a, one_way.b) == ("4", "6")
    assert sum(e.one_way for e in parts.edges) == 1
    assert pairs[frozenset(("0", "2"))].pushback and pairs[frozenset(("0", "2"))].taxiway == "Gate"
    assert parts.runway_node_ids == {"5"}
    assert [s.name for s in parts.ramp_starts] == ["Tie_Down"]  # a parking with no arc
    gate = parts.nodes["0"]
    assert gate.name == "Gate1" and gate.kind == NodeKind.GATE and gate.heading_deg == 270.0
    assert parts.icao == "KTST"


def test_groundnet_alone_joins_the_ramp_start_and_derives_a_hold_short(sources):
    airport = load_airport(str(sources.groundnet))
    assert len(airport.nodes) == 7 and len(airport.edges) == 6
    hold = airport.nodes["4"]
    assert hold.kind == NodeKind.HOLD_SHORT and hold.derived and hold.name == "HS A"
    assert airport.nodes["5"].kind == NodeKind.RUNWAY
    link = [e for e in airport.edges if e.derived]
    assert len(link) == 1 and link[0].a == "1"
    assert link[0].b == "6"  # the nearest intersection: not the gate, the runway or the hold-short node
    assert airport.find_node("tie down").id == "1"
    assert airport.find_node("gate1").id == "0"


def test_apt_dat_rows(sources):
    parts = read_apt_dat(sources.apt_dat)
    assert (parts.icao, parts.name) == ("KTST", "Test Field")
    assert parts.elevation_m == pytest.approx(900 * 0.3048)
    (runway,) = parts.runways
    assert runway.name == "09/27" and runway.width_m == 30.0
    assert runway.ends[0].displaced_threshold_m == 50.0
    assert runway.ends[0].heading_deg == pytest.approx(90.0, abs=0.01)
    assert runway.ends[1].heading_deg == pytest.approx(270.0, abs=0.01)
    assert parts.runway_node_ids == {"2", "3"}
    assert parts.active_zone_edges == {frozenset(("1", "2")), frozenset(("2", "3"))}
    (hangar,) = parts.ramp_starts
    assert (hangar.name, hangar.kind, hangar.heading_deg) == ("Hangar 7", NodeKind.HANGAR, 270.0)
    widths = {e.taxiway: e.width_m for e in parts.edges}
    assert widths["A"] == 15.0  # taxiway_C: ICAO code letter C


def test_apt_dat_airport_marks_the_active_zone_boundary_and_names_runway_ends(sources):
    airport = load_airport(str(sources.apt_dat))
    assert airport.nodes["1"].kind == NodeKind.HOLD_SHORT  # where taxiway A enters the active zone
    assert airport.nodes["0"].kind == NodeKind.INTERSECTION
    runway_edges = [e for e in airport.edges if e.runway]
    assert [(e.a, e.b, e.runway) for e in runway_edges] == [("2", "3", "09/27")]
    assert airport.find_node("RWY 09").id == "3"  # nearest the 09 end at -92.010
    assert airport.find_node("rwy 27").id == "2"
    assert airport.find_node("HS 09/27 A").id == "1"
    assert airport.find_node("Hangar 7").kind == NodeKind.HANGAR


def test_ourairports_runways_in_metres_and_filtered_by_airport(sources):
    parts = read_ourairports_runways(sources.runways, "ktst")
    (runway,) = parts.runways  # the closed 18/36 is left out, KOTH is another airport
    assert runway.name == "09/27"
    assert runway.width_m == pytest.approx(30.48)
    le, he = runway.ends
    assert le.elevation_m == pytest.approx(304.8) and he.elevation_m == pytest.approx(990 * 0.3048)
    assert le.displaced_threshold_m == pytest.approx(328 * 0.3048) and he.displaced_threshold_m == 0.0
    assert le.heading_deg == 90.0
    with pytest.raises(InputError, match="2 airports"):
        read_ourairports_runways(sources.runways)


def test_sources_combine_with_reference_point_and_ourairports_runways(sources):
    airport = import_airport([sources.apt_dat, sources.runways, sources.reference])
    assert (airport.ref_lat, airport.ref_lon) == (40.0005, -92.005)
    assert airport.elevation_m == pytest.approx(984.25 * 0.3048)
    assert airport.runways[0].ends[0].displaced_threshold_m == pytest.approx(328 * 0.3048)  # OurAirports won
    assert len(airport.sources) == 4 and airport.sources[-1].startswith("derived by taxitest")
    x, y = airport.xy("2")
    assert math.hypot(x, y) == pytest.approx(55.5, abs=0.5)  # 0.0005 deg of latitude south of the reference


def test_runway_ident_has_two_digits():
    assert [runway_ident(i) for i in ("5", "9L", "23", "05", "H1")] == ["05", "09L", "23", "05", "H1"]


def test_two_networks_are_refused(sources):
    with pytest.raises(InputError, match="exactly one taxi network"):
        import_airport([sources.apt_dat, sources.groundnet])
