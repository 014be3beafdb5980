"""The project's GeoJSON airport file: exact round trip, GeoJSON shape, and the import command."""

import json

import pytest
from hypothesis import given, settings, strategies as st

from taxitest.airport.geojson_file import geojson_text, read_geojson, write_geojson
from taxitest.airport.loading import import_airport, load_airport
from taxitest.cli import main
from taxitest.errors import InputWarning


def test_round_trip_is_exact(sources, tmp_path):
    with pytest.warns(InputWarning, match="no runway data"):
        airport = import_airport([sources.groundnet])
    path = tmp_path / "KTST.geojson"
    write_geojson(airport, path)
    again = read_geojson(path)
    assert again.nodes == airport.nodes
    assert again.edges == airport.edges
    assert again.runways == airport.runways
    assert (again.icao, again.ref_lat, again.ref_lon, again.elevation_m, again.sources) == (
        airport.icao, airport.ref_lat, airport.ref_lon, airport.elevation_m, airport.sources
    )
    assert geojson_text(again) == path.read_text()
    assert load_airport(str(path)).nodes == airport.nodes


def test_file_is_a_feature_collection_with_lon_lat_order(sources):
    airport = import_airport([sources.apt_dat, sources.runways, sources.reference])
    doc = json.loads(geojson_text(airport))
    assert doc["type"] == "FeatureCollection" and doc["airport"]["icao"] == "KTST"
    by_kind = {}
    for f in doc["features"]:
        by_kind.setdefault(f["properties"]["feature"], []).append(f)
    assert {k: len(v) for k, v in by_kind.items()} == {"node": 5, "edge": 4, "runway": 1}
    node = next(f for f in by_kind["node"] if f["properties"]["id"] == "0")
    assert node["geometry"] == {"type": "Point", "coordinates": [-92.005, 40.001]}
    runway = by_kind["runway"][0]
    assert runway["geometry"]["coordinates"] == [[-92.01, 40.0], [-92.0, 40.0]]
    assert [e["ident"] for e in runway["properties"]["ends"]] == ["09", "27"]


def test_import_command_writes_the_file_and_prints_a_summary(sources, tmp_path, capsys):
    out = tmp_path / "airports" / "KTST.geojson"
    files = [str(sources.apt_dat), str(sources.runways), str(sources.reference)]
    code = main(["airport", "import", *files, "--out", str(out)])
    assert code == 0
    line = capsys.readouterr().out.strip()
    assert line == f"KTST: 5 nodes, 4 edges (1 derived), 1 runways, 1 stands -> {out}"
    assert read_geojson(out).find_node("Hangar 7").id == "R1"


def test_show_command_lists_names(sources, capsys):
    assert main(["airport", "show", str(sources.apt_dat)]) == 0
    out = capsys.readouterr().out
    assert "hangar       Hangar 7" in out and "RWY 09" in out and "HS 09/27 A" in out


def _depth_by_the_letter(text: str) -> int:
    """The nesting guard's rule written out: strings "(?:[^"\\]|\\.)*" removed, then a running count."""
    import re

    depth = deepest = 0
    for ch in re.findall(r"[\[\]{}]", re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)):
        depth += 1 if ch in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


@settings(max_examples=300)
@given(st.text(alphabet='[]{}"\\ a:,\n', max_size=60))
def test_the_nesting_guard_counts_as_its_rule_says(text):
    from taxitest.airport.geojson_file import _nesting_depth

    assert _nesting_depth(text) == _depth_by_the_letter(text)


def test_the_nesting_guard_on_the_bundled_airports():
    from taxitest.airport.geojson_file import _nesting_depth
    from taxitest.resources import find_named

    for name in ("KLAF", "EGLL"):
        text = find_named(name, "airports", ".geojson").read_text()
        assert _nesting_depth(text) == _depth_by_the_letter(text) == 6
