"""Degenerate, non-finite or out-of-range airport data: one line naming the file and the value, exit 2
(or, where the importer can repair it, a one-line warning); `airport import` never writes a file that
its own loader rejects."""

import copy
import json
import os
import random
import warnings

import pytest

from taxitest.airport.geojson_file import geojson_text, read_geojson
from taxitest.airport.loading import import_airport, load_airport
from taxitest.airport.parts import MAX_FILE_BYTES
from taxitest.cli import main
from taxitest.errors import InputError, InputWarning
from taxitest.resources import bundled_folder
from taxitest.routing import RoutePlanner


def cli_error(capsys, *argv) -> str:
    """The one line that a bad-input command prints; asserts exit 2 and no traceback."""
    assert main(list(argv)) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if not ln.startswith("taxitest: warning:")]
    assert len(lines) == 1 and lines[0].startswith("taxitest: error: ") and "Traceback" not in err
    return lines[0].removeprefix("taxitest: error: ")


@pytest.fixture
def ktst(sources, tmp_path):
    """The apt.dat + OurAirports + airportsdata fixture as a GeoJSON document (a dict) and a writer."""
    doc = json.loads(geojson_text(import_airport([sources.apt_dat, sources.runways, sources.reference])))

    def write(d, name="KTST.geojson"):
        path = tmp_path / name
        path.write_text(json.dumps(d))
        return str(path)

    return doc, write


def feature(doc, kind, **props):
    return next(f for f in doc["features"] if f["properties"]["feature"] == kind
                and all(f["properties"].get(k) == v for k, v in props.items()))


def test_a_nan_parking_heading_is_refused_and_nothing_is_written(sources, tmp_path, capsys):
    original = sources.groundnet.read_text()
    for value in ("nan", "inf", "-Infinity"):
        text = original.replace('heading="-90"', f'heading="{value}"')
        bad = sources.write("KTST.groundnet.xml", text)
        out = tmp_path / "KTST.geojson"
        message = cli_error(capsys, "airport", "import", str(bad), "--out", str(out))
        assert message == f"KTST.groundnet.xml: line 5: <Parking>: heading='{value}' is not a finite number of degrees"
        assert not out.exists()


def test_geojson_writer_refuses_non_finite_values(sources, tmp_path):
    import dataclasses

    airport = import_airport([sources.apt_dat])
    node = airport.nodes["R1"]
    airport.nodes["R1"] = dataclasses.replace(node, heading_deg=float("nan"))
    from taxitest.airport.geojson_file import write_geojson

    with pytest.raises((InputError, ValueError)):
        write_geojson(airport, tmp_path / "x.geojson")
    assert not (tmp_path / "x.geojson").exists()


def test_colocated_nodes_are_merged_with_a_warning_on_import(sources, tmp_path, capsys):
    # taxi node 3 moved onto node 2 (the arc 2-3 becomes zero-length)
    text = sources.groundnet.read_text().replace(
        '<node index="3" lat="N40 24.920000"', '<node index="3" lat="N40 24.940000"')
    bad = sources.write("KTST.groundnet.xml", text)
    out = tmp_path / "KTST.geojson"
    assert main(["airport", "import", str(bad), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert ("taxitest: warning: KTST.groundnet.xml: 1 node(s) at the same place as another (less than 1 cm apart) "
            "merged into it: 3 into 2") in err
    airport = read_geojson(out)  # what import wrote, the loader reads
    assert "3" not in airport.nodes and {"2", "4"} in [{e.a, e.b} for e in airport.edges]


def test_two_stands_at_one_place_are_refused(sources, tmp_path, capsys):
    text = sources.groundnet.read_text().replace(
        'lat="N40 24.960000" lon="W86 55.900000"', 'lat="N40 24.950000" lon="W86 56.000000"')
    bad = sources.write("KTST.groundnet.xml", text)
    message = cli_error(capsys, "airport", "import", str(bad), "--out", str(tmp_path / "x.geojson"))
    assert message.startswith("KTST.groundnet.xml: stands 'Gate1' (id 0) and 'Tie_Down' (id 1) are at one place")


def test_geojson_zero_length_edge_is_refused(ktst, capsys):
    doc, write = ktst
    feature(doc, "node", id="1")["geometry"]["coordinates"] = feature(doc, "node", id="0")["geometry"]["coordinates"]
    message = cli_error(capsys, "airport", "show", write(doc))
    assert message.startswith("KTST.geojson: nodes '0' and '1' are 0.0 mm apart; expected distinct places")


@pytest.mark.parametrize("width", [0, -5.0, 1e9])
def test_geojson_bad_widths_are_refused(ktst, capsys, width):
    doc, write = ktst
    feature(doc, "edge", a="0")["properties"]["width_m"] = width
    assert cli_error(capsys, "airport", "show", write(doc)) == (
        f"KTST.geojson: edge '0'-'1': width {float(width)!r} m; expected 0 < width ≤ 200 m")
    doc = ktst[0]
    feature(doc, "edge", a="0")["properties"]["width_m"] = 15.0
    feature(doc, "runway")["properties"]["width_m"] = width
    message = cli_error(capsys, "airport", "show", write(doc))
    assert message.startswith(f"KTST.geojson: runway '09/27': width {float(width)!r} m")


def test_apt_dat_runway_width_zero_and_zero_length_are_refused(sources, tmp_path, capsys):
    row = sources.apt_dat.read_text()
    zero_width = row.replace("100 30.00 1", "100 0.00 1")
    message = cli_error(capsys, "airport", "show", str(sources.write("KTST.apt.dat", zero_width)))
    assert message == "KTST.apt.dat: line 5: row 100: runway width '0.00' m; expected a width > 0"
    same_ends = row.replace("27  40.00000000 -092.00000000", "27  40.00000000 -092.01000000")
    message = cli_error(capsys, "airport", "show", str(sources.write("KTST.apt.dat", same_ends)))
    assert message == ("KTST.apt.dat: line 5: row 100: runway 09/27 is 0.0 m long; expected 30 to 10000 m "
                       "between its two ends")


def test_ourairports_widths_and_zero_length_runway(sources, tmp_path, capsys):
    out = str(tmp_path / "x.geojson")
    header, first, *rest = sources.runways.read_text().splitlines()
    unknown = first.replace(',2800,100,', ',2800,0,')
    path = sources.write("runways.csv", "\n".join([header, unknown, *rest]))
    with pytest.warns(InputWarning, match=r"runways.csv: line 2: runway 09/27: width_ft = 0 read as unknown"):
        airport = import_airport([sources.apt_dat, path])
    assert airport.runways[0].width_m is None
    negative = first.replace(',2800,100,', ',2800,-100,')
    path = sources.write("runways.csv", "\n".join([header, negative, *rest]))
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), str(path), "--out", out)
    assert message == "runways.csv: line 2: runway 09/27: width_ft = -100; expected a width ≥ 0 ft"
    same = first.replace('"27",40.0,-92.0,', '"27",40.0,-92.01,')
    path = sources.write("runways.csv", "\n".join([header, same, *rest]))
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), str(path), "--out", out)
    assert message.startswith("runways.csv: line 2: runway 09/27 is 0.0 m long; expected 30 to 10000 m")
    nan = first.replace(',990,270,', ',990,nan,')
    path = sources.write("runways.csv", "\n".join([header, nan, *rest]))
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), str(path), "--out", out)
    assert message == "runways.csv: line 2: column he_heading_degT = 'nan'; expected a finite number"


def test_geojson_zero_length_runway_is_refused(ktst, capsys):
    doc, write = ktst
    rw = feature(doc, "runway")["geometry"]["coordinates"]
    rw[1] = list(rw[0])
    assert cli_error(capsys, "airport", "show", write(doc)) == (
        "KTST.geojson: runway '09/27' is 0.0 m long; expected 30 to 10000 m between its two ends")


@pytest.mark.parametrize("key,value,expected", [
    ("ref_lat", 91, "ref_lat 91.0; expected a latitude in [-90, 90] degrees"),
    ("ref_lon", 500, "ref_lon 500.0; expected a longitude in [-180, 180] degrees"),
    ("elevation_m", 1e6, "elevation_m 1000000.0; expected -500 to 9000 m"),
    ("icao", "../../x", "icao '../../x'; expected an airport code"),
])
def test_geojson_reference_point_out_of_range(ktst, capsys, key, value, expected):
    doc, write = ktst
    doc["airport"][key] = value
    message = cli_error(capsys, "plan", write(doc), "--from", "Hangar 7", "--to", "09")
    assert message.startswith(f"KTST.geojson: {expected}")


def test_coordinates_must_lie_within_the_airport(ktst, capsys):
    doc, write = ktst
    feature(doc, "node", id="0")["geometry"]["coordinates"] = [-92.6, 40.0]  # 51 km west
    assert cli_error(capsys, "airport", "show", write(doc)).startswith(
        "KTST.geojson: node '0' is 50.8 km from the airport reference point; expected within 30 km")
    doc = ktst[0]
    feature(doc, "node", id="0")["geometry"]["coordinates"] = [10**400, 40.0]
    assert "are not [lon, lat] in degrees" in cli_error(capsys, "airport", "show", write(doc))


def test_geojson_heading_out_of_range(ktst, capsys):
    doc, write = ktst
    feature(doc, "node", id="R1")["properties"]["heading_deg"] = 400.0
    assert cli_error(capsys, "airport", "show", write(doc)) == (
        "KTST.geojson: node 'R1': heading_deg 400.0; expected a true heading in [0, 360] degrees")


def test_all_one_way_network_is_one_line(ktst, capsys):
    """KLAF with every edge one-way (a -> b as written): stands whose junction has no way out used to
    raise NetworkXError while the planner was being built."""
    _, write = ktst
    doc = json.loads((bundled_folder("airports") / "KLAF.geojson").read_text())
    for f in doc["features"]:
        if f["properties"]["feature"] == "edge":
            f["properties"]["one_way"] = True
    message = cli_error(capsys, "plan", write(doc, "KLAF.geojson"), "--from", "Hangar 05", "--to", "RWY 28")
    assert message.startswith("no feasible route from 'Hangar 05' to 'RWY 28'")


def test_deep_nesting_and_bad_bytes_are_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.geojson"
    deep.write_text('{"type": "FeatureCollection", "airport": ' + "[" * 100000 + "]" * 100000 + "}")
    assert cli_error(capsys, "airport", "show", str(deep)) == (
        "deep.geojson: JSON nested 100001 levels deep; expected a GeoJSON airport file (at most 32)")
    binary = tmp_path / "bin.geojson"
    binary.write_bytes(b'{"type": "\xff\xfe"}')
    assert cli_error(capsys, "airport", "show", str(binary)) == (
        "bin.geojson: byte 10: not UTF-8 text; expected a GeoJSON airport file")


def test_files_are_checked_before_they_are_read(tmp_path, capsys):
    big = tmp_path / "big.geojson"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk used
    assert cli_error(capsys, "airport", "show", str(big)) == (
        f"{big}: 64 MiB; expected an airport file of at most 64 MiB")
    fifo = tmp_path / "pipe.geojson"
    os.mkfifo(fifo)
    assert cli_error(capsys, "plan", str(fifo), "--from", "a", "--to", "b") == (
        f"{fifo}: is not a regular file; expected an airport file (a regular file)")
    assert cli_error(capsys, "airport", "import", str(fifo), "--out", str(tmp_path / "x.geojson")).endswith(
        "is not a regular file; expected an airport file (a regular file)")
    assert cli_error(capsys, "airport", "show", "/dev/zero") == (
        "/dev/zero: is not a regular file; expected an airport file (a regular file)")
    folder = tmp_path / "folder.geojson"
    folder.mkdir()
    message = cli_error(capsys, "airport", "show", str(folder))
    assert message.endswith("is a folder; expected an airport file (a regular file)")


def test_allow_runway_must_name_a_runway(ktst, capsys):
    doc, write = ktst
    path = write(doc)
    message = cli_error(capsys, "plan", path, "--from", "Hangar 7", "--to", "RWY 27", "--allow-runway", "99/99")
    assert message == ("KTST: no runway '99/99' to allow (--allow-runway, route.allow_runways); "
                       "the runways are 09/27")
    assert main(["plan", path, "--from", "Hangar 7", "--to", "RWY 27", "--allow-runway", "27/9"]) == 0


def test_import_out_must_be_a_geojson_name(sources, tmp_path, capsys):
    assert cli_error(capsys, "airport", "import", str(sources.apt_dat), "--out", str(tmp_path / "x.txt")) == (
        f"--out {tmp_path / 'x.txt'}: expected a .geojson file name")


def _mutants(doc, rng, count):
    """Seeded mutants of a GeoJSON airport document: one value replaced, or one key dropped."""
    bad_values = [float("nan"), float("inf"), -float("inf"), 1e308, -1.0, 0, 10**30, "", "x", None, [], {},
                  True, [1e308, 1e308], [0.0], 500.0, -91.0]
    paths = []

    def walk(value, path):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, path + [k])
        elif isinstance(value, list):
            for i, v in enumerate(value):
                walk(v, path + [i])
        if path:
            paths.append(path)

    walk(doc, [])
    for _ in range(count):
        d = copy.deepcopy(doc)
        path = rng.choice(paths)
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if rng.random() < 0.2 and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = copy.deepcopy(rng.choice(bad_values))
        yield d


def test_mutated_airport_files_load_or_fail_in_one_line(ktst, tmp_path):
    """300 seeded mutants: each loads (and then plans or fails with an InputError) or is an InputError;
    nothing else escapes, and what loads holds only finite coordinates."""
    doc, _ = ktst
    rng = random.Random(8)
    outcomes = {"loaded": 0, "refused": 0}
    path = tmp_path / "KTST.geojson"
    for d in _mutants(doc, rng, 300):
        path.write_text(json.dumps(d))  # NaN/Infinity are written as JSON's non-standard literals
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)
            try:
                airport = load_airport(str(path))
            except InputError as exc:
                assert "\n" not in str(exc)
                outcomes["refused"] += 1
                continue
            outcomes["loaded"] += 1
            for n in airport.nodes.values():
                assert abs(n.lat) <= 90 and abs(n.lon) <= 180
            try:
                RoutePlanner(airport, 5.0, 150.0).plan("Hangar 7", "RWY 27")
            except InputError as exc:
                assert "\n" not in str(exc)
    assert outcomes["refused"] > 100 and outcomes["loaded"] > 20  # the mutator reached both sides


def test_import_icao_must_be_a_plain_code(sources, tmp_path, capsys):
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), "--icao", "../x", "--out",
                        str(tmp_path / "x.geojson"))
    assert message == "--icao '../x': expected an airport code of 1 to 16 letters, digits, '-' or '_'"


def test_runways_flag_takes_runway_files_only(sources, tmp_path, capsys):
    out = str(tmp_path / "x.geojson")
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), "--runways", str(sources.groundnet),
                        "--out", out)
    assert message == (f"{sources.groundnet}: --runways takes an OurAirports runways.csv or an X-Plane apt.dat; "
                       "this is a groundnet file")
    message = cli_error(capsys, "airport", "import", str(sources.apt_dat), "--runways", str(tmp_path / "none.csv"),
                        "--out", out)
    assert message == f"{tmp_path / 'none.csv'}: cannot read an airport file (No such file or directory)"
