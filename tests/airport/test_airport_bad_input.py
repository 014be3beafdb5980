"""Malformed or truncated airport files give one InputError line naming the file and the line or element."""

import json

import pytest

from taxitest.airport.geojson_file import geojson_text, read_geojson
from taxitest.airport.loading import import_airport, load_airport
from taxitest.cli import main
from taxitest.errors import InputError


def error_of(call, *args) -> str:
    with pytest.raises(InputError) as info:
        call(*args)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_truncated_groundnet_names_file_and_line(sources):
    text = sources.groundnet.read_text()
    cut = sources.write("KTST.groundnet.xml", text[: text.index("<arc begin=\"4\"")])
    message = error_of(load_airport, str(cut))
    assert message.startswith("KTST.groundnet.xml: line ")
    assert "not well-formed XML" in message


def test_groundnet_bad_coordinate_names_element_and_line(sources):
    text = sources.groundnet.read_text().replace('lat="N40 24.920000"', 'lat="N40 24,92"')
    bad = sources.write("KTST.groundnet.xml", text)
    message = error_of(load_airport, str(bad))
    assert message.startswith("KTST.groundnet.xml: line 10: <node>: lat='N40 24,92'")


def test_groundnet_arc_to_unknown_node(sources):
    text = sources.groundnet.read_text().replace('<arc begin="4" end="6"', '<arc begin="4" end="66"')
    message = error_of(load_airport, str(sources.write("KTST.groundnet.xml", text)))
    assert "line 22" in message and "no Parking or node has index 66" in message


def test_truncated_apt_dat(sources):
    text = sources.apt_dat.read_text()
    cut = sources.write("KTST.apt.dat", text[: text.index("1300")])
    message = error_of(load_airport, str(cut))
    assert message.startswith("KTST.apt.dat: line 14:") and "'99'" in message


def test_apt_dat_bad_row_names_line(sources):
    text = sources.apt_dat.read_text().replace("40.00050000 -092.00500000", "40.0005O000 -092.00500000")
    message = error_of(load_airport, str(sources.write("bad.apt.dat", text)))
    assert message == "bad.apt.dat: line 7: row 1201: latitude '40.0005O000' is not a number"
    short = sources.apt_dat.read_text().replace("1202 0 1 twoway taxiway_C A", "1202 0 1")
    message = error_of(load_airport, str(sources.write("KTST.apt.dat", short)))
    assert message.startswith("KTST.apt.dat: line 10: row 1202: expected")


def test_runways_csv_missing_column_and_truncated_row(sources):
    header, *rows = sources.runways.read_text().splitlines()
    no_width = sources.write("runways.csv", "\n".join([header.replace('"width_ft"', '"wide"'), *rows]))
    message = error_of(import_airport, [sources.apt_dat, no_width])
    assert message.startswith("runways.csv: line 1: missing column(s) width_ft")
    cut = sources.write("runways.csv", "\n".join([header, rows[0][:40]]))
    message = error_of(import_airport, [sources.apt_dat, cut])
    assert message.startswith("runways.csv: line 2:") and "truncated" in message


def test_geojson_errors(sources, tmp_path):
    airport = load_airport(str(sources.apt_dat))
    text = geojson_text(airport)
    path = tmp_path / "KTST.geojson"
    path.write_text(text[: len(text) // 2])
    assert error_of(read_geojson, path).startswith("KTST.geojson: line ")
    doc = json.loads(text)
    del doc["features"][1]["properties"]["kind"]
    path.write_text(json.dumps(doc))
    assert error_of(read_geojson, path) == "KTST.geojson: feature 1 (node): missing 'kind'"
    doc = json.loads(text)
    doc["features"][-2]["properties"]["b"] = "nowhere"
    path.write_text(json.dumps(doc))
    assert "edge end 'nowhere' is not the id of a node feature" in error_of(read_geojson, path)


def test_unknown_airport_name():
    message = error_of(load_airport, "nowhere")
    assert "no such file and no NOWHERE.geojson in the working folder, $TAXITEST_PATH" in message
    assert "KLAF" in message  # the bundled airports are listed


def test_cli_prints_one_line_and_exits_2(sources, tmp_path, capsys):
    text = sources.apt_dat.read_text()
    cut = sources.write("KTST.apt.dat", text[: text.index("99")])
    assert main(["airport", "import", str(cut), "--out", str(tmp_path / "x.geojson")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("taxitest: error: KTST.apt.dat: line ")
    assert not (tmp_path / "x.geojson").exists()
