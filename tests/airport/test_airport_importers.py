"""Importers and the combiner on tiny hand-written files with known answers."""

import json
import math

import pytest

from taxitest.airport.apt_dat import read_apt_dat, runway_ident
from taxitest.airport.geojson_file import read_geojson
from taxitest.airport.groundnet import parse_coordinate, read_groundnet
from taxitest.airport.loading import import_airport, load_airport
from taxitest.airport.model import NodeKind
from taxitest.airport.ourairports import read_ourairports_runways
from taxitest.cli import main
from taxitest.errors import InputError, InputWarning

from named_sources import NAMED_APT_DAT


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
    with pytest.warns(InputWarning, match="no runway data"):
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


# A groundnet of the KAPT field (conftest.NAMED_APT_DAT): its two runway-end nodes are marked isOnRunway,
# but a groundnet holds no runway data.
KAPT_GROUNDNET = """<?xml version="1.0"?>
<groundnet>
  <parkingList>
    <Parking index="14" type="gate" name="Stand 1" lat="40.00198115" lon="-85.99297353" heading="180" radius="18"/>
  </parkingList>
  <TaxiNodes>
    <node index="10" lat="40.00000000" lon="-86.00000000" isOnRunway="1"/>
    <node index="11" lat="39.99999915" lon="-85.98594747" isOnRunway="1"/>
    <node index="12" lat="40.00135093" lon="-86.00000000" isOnRunway="0"/>
    <node index="13" lat="40.00135008" lon="-85.98594719" isOnRunway="0"/>
    <node index="15" lat="40.00135072" lon="-85.99297360" isOnRunway="0"/>
  </TaxiNodes>
  <TaxiWaySegments>
    <arc begin="10" end="12" name="A"/><arc begin="12" end="10" name="A"/>
    <arc begin="12" end="15" name="A"/><arc begin="15" end="12" name="A"/>
    <arc begin="15" end="13" name="A"/><arc begin="13" end="15" name="A"/>
    <arc begin="13" end="11" name="A"/><arc begin="11" end="13" name="A"/>
    <arc begin="14" end="15" name="S"/><arc begin="15" end="14" name="S"/>
  </TaxiWaySegments>
</groundnet>
"""

KAPT_RUNWAYS_CSV = (
    '"id","airport_ref","airport_ident","length_ft","width_ft","surface","lighted","closed","le_ident",'
    '"le_latitude_deg","le_longitude_deg","le_elevation_ft","le_heading_degT","le_displaced_threshold_ft",'
    '"he_ident","he_latitude_deg","he_longitude_deg","he_elevation_ft","he_heading_degT","he_displaced_threshold_ft"\n'
    '1,1,"KAPT",3937,150,"ASP",1,0,"09",40.0,-86.0,900,90,,"27",39.99999915,-85.98594747,900,270,\n'
)


def test_groundnet_alone_warns_and_runway_ends_say_how_to_add_runways(sources, capsys):
    net = sources.write("KAPT.groundnet.xml", KAPT_GROUNDNET)
    with pytest.warns(InputWarning, match=r"KAPT.groundnet.xml: no runway data, so runway ends cannot be goals"):
        airport = import_airport([net])
    assert airport.runways == []
    assert main(["plan", str(net), "--from", "Stand 1", "--to", "27"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("taxitest: warning: KAPT.groundnet.xml: no runway data") and "--runways FILE" in err[0]
    assert err[1] == ("taxitest: error: KAPT: no runway end '27': this airport has no runway data; import it with "
                      "--runways FILE (an OurAirports runways.csv or an apt.dat with runway rows)")


@pytest.mark.parametrize("runways", ["KAPT.apt.dat", "runways.csv"])
def test_runways_flag_adds_runway_data_to_a_groundnet(sources, tmp_path, capsys, runways):
    net = sources.write("KAPT.groundnet.xml", KAPT_GROUNDNET)
    sources.write("KAPT.apt.dat", NAMED_APT_DAT)  # it has a taxi network of its own: only its runways are taken
    sources.write("runways.csv", KAPT_RUNWAYS_CSV)
    out = tmp_path / "KAPT.geojson"
    assert main(["airport", "import", str(net), "--runways", str(sources.folder / runways), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out.startswith("KAPT: 6 nodes, 6 edges (1 derived), 1 runways, 1 stands")
    airport = read_geojson(out)
    (runway,) = airport.runways
    assert runway.name == "09/27" and runway.width_m == pytest.approx(30.0 if runways.endswith(".dat") else 45.72)
    assert [(e.ident, e.node) for e in runway.ends] == [("09", "10"), ("27", "11")]
    assert any(e.derived and e.runway == "09/27" and {e.a, e.b} == {"10", "11"} for e in airport.edges)
    assert main(["plan", str(out), "--from", "Stand 1", "--to", "27", "--json"]) == 0
    route = json.loads(capsys.readouterr().out)
    assert route["nodes"] == ["14", "15", "13", "11"] and route["length_m"] == pytest.approx(820.0, abs=0.5)
