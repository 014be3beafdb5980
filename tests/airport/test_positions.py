"""The airport positions cache (taxitest.airport.positions): positions read back equal the projected ones bit for
bit, the loader's checks and messages are unchanged, and a damaged or foreign file is never used."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from taxitest.airport import positions
from taxitest.airport.geojson_file import read_geojson
from taxitest.errors import InputError
from taxitest.resources import find_named

APRON = Path(__file__).resolve().parents[1] / "fixtures" / "pushback_apron.geojson"


def _klaf() -> Path:
    return find_named("KLAF", "airports", ".geojson")


def assert_same_positions(a, b) -> None:
    assert list(a.nodes) == list(b.nodes) and a.runways == b.runways
    for i in a.nodes:
        x, y = a.xy(i), b.xy(i)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), i
    for rw in a.runways:
        assert a.runway_xy(rw).tobytes() == b.runway_xy(rw).tobytes(), rw.name


@pytest.mark.parametrize("path", [_klaf(), APRON], ids=["KLAF", "apron"])
def test_cached_positions_equal_the_projected_ones_bit_for_bit(path, tmp_path):
    projected = read_geojson(path)
    first, how = positions.read_geojson_cached(path, tmp_path)
    assert how == "projected"
    again, how = positions.read_geojson_cached(path, tmp_path)
    assert how == "cache"
    assert "_proj" not in again.frame.__dict__  # nothing was projected: pyproj was not needed
    assert again == projected  # the same nodes, edges, runways and metadata
    assert_same_positions(projected, first)
    assert_same_positions(projected, again)


def _positions_file(folder: Path) -> Path:
    (path,) = folder.glob("airport-*.json")
    return path


@pytest.mark.parametrize("damage", ["garbage", "truncated", "one_number", "another_airport", "a_node_less",
                                    "node_moved", "runway_end_moved"])
def test_a_damaged_or_foreign_positions_file_is_projected_again_never_used(damage, tmp_path):
    airport = _klaf() if damage == "runway_end_moved" else APRON  # the apron has no runway
    good, _ = positions.read_geojson_cached(airport, tmp_path)
    path = _positions_file(tmp_path)
    text = path.read_text()
    doc = json.loads(text)
    if damage == "garbage":
        path.write_text("not positions" * 10)
    elif damage == "truncated":
        path.write_text(text[: len(text) // 2])
    elif damage == "one_number":  # the digest no longer matches
        first = next(iter(doc["positions"]["nodes"]))
        doc["positions"]["nodes"][first][0] += 1e-9
        path.write_text(json.dumps(doc))
    elif damage == "another_airport":
        positions.read_geojson_cached(_klaf(), tmp_path / "other")
        path.write_bytes(_positions_file(tmp_path / "other").read_bytes())
    else:  # consistent digest and key (made again after the edit), but not this airport's positions
        if damage == "a_node_less":
            doc["positions"]["nodes"].popitem()
        elif damage == "node_moved":  # 2 m off its taxiway
            doc["positions"]["nodes"][next(iter(doc["positions"]["nodes"]))][1] += 2.0
        else:
            doc["positions"]["runways"][0][1][0] -= 2.0
        doc["digest"] = positions._digest(doc["positions"])
        path.write_text(json.dumps(doc))
    again, how = positions.read_geojson_cached(airport, tmp_path)
    assert how == "projected"
    assert_same_positions(good, again)
    assert positions.read_geojson_cached(airport, tmp_path)[1] == "cache"  # replaced by a whole file


def test_a_changed_file_is_projected_and_checked_again(tmp_path):
    copy = tmp_path / "apron.geojson"
    copy.write_bytes(APRON.read_bytes())
    positions.read_geojson_cached(copy, tmp_path / "cache")
    doc = json.loads(copy.read_text())
    node = next(f for f in doc["features"] if f["properties"]["feature"] == "node")
    node["geometry"]["coordinates"][1] += 1.0  # a degree north: about 111 km from its edges' lines
    copy.write_text(json.dumps(doc))
    with pytest.raises(InputError) as cached:
        positions.read_geojson_cached(copy, tmp_path / "cache")
    with pytest.raises(InputError) as plain:
        read_geojson(copy)
    assert str(cached.value) == str(plain.value)


def test_an_unwritable_cache_folder_only_costs_the_projection(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    airport, how = positions.read_geojson_cached(APRON, blocker / "airports")
    assert how.startswith("projected, not cached (")
    assert_same_positions(airport, read_geojson(APRON))


@pytest.mark.parametrize("lat0", [0.0, 40.4, 67.0, -54.8, 89.0])
def test_the_estimate_without_pyproj_is_within_its_tolerance_up_to_20_km(lat0):
    import numpy as np

    from taxitest.frames import LocalFrame

    frame = LocalFrame(lat0, -86.9)
    x, y = np.meshgrid(np.linspace(-20_000.0, 20_000.0, 9), np.linspace(-20_000.0, 20_000.0, 9))
    lat, lon = frame.to_geodetic(x.ravel(), y.ravel())
    for xi, yi, la, lo in zip(x.ravel(), y.ravel(), lat, lon):
        ex, ey = positions.spherical_aeqd(lat0, -86.9, float(la), float(lo))
        assert np.hypot(ex - xi, ey - yi) < 0.35 * positions.PLAUSIBLE_M
