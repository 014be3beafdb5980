"""Load an airport from what a user types: a name (see taxitest.resources), or a path to a source file.

Formats are told apart by suffix and, failing that, by the first bytes of the file:
.geojson/.json (the project's file), .xml (FlightGear groundnet), .dat (X-Plane apt.dat),
.csv (OurAirports runways.csv or an airportsdata table). The importers are imported when a source file
needs one: loading the project's own file (every run) reads none of them.
"""

from __future__ import annotations

from pathlib import Path

from taxitest.airport.model import Airport
from taxitest.airport.parts import AirportParts, check_source_file
from taxitest.airport.positions import read_geojson_cached
from taxitest.errors import InputError, nearest_choice
from taxitest.resources import find_named, known_names, searched

SUFFIXES = (".geojson", ".json", ".xml", ".dat", ".csv")


def source_format(path: Path) -> str:
    """'geojson', 'groundnet', 'apt.dat', 'runways' or 'reference' for a file, from suffix and content."""
    name = path.name.lower()
    check_source_file(path, "an airport file")
    try:
        with open(path, "rb") as f:
            head = f.read(4096).decode("utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the airport file ({exc.strerror})") from None
    first = head.lstrip("\ufeff").lstrip()
    if name.endswith((".geojson", ".json")) or first.startswith("{"):
        return "geojson"
    if name.endswith(".xml") or first.startswith("<"):
        return "groundnet"
    if ".dat" in name or first[:1] in ("I", "A") and first[1:2] in ("\n", "\r"):
        return "apt.dat"
    if name.endswith(".csv"):
        from taxitest.airport.airportsdata import is_airportsdata_csv
        from taxitest.airport.ourairports import is_runways_csv

        header = first.splitlines()[0] if first else ""
        if is_runways_csv(header):
            return "runways"
        if is_airportsdata_csv(header):
            return "reference"
    raise InputError(
        f"{path}: unknown airport file format; expected .geojson, a FlightGear groundnet .xml, "
        "an X-Plane apt.dat, an OurAirports runways.csv or an airportsdata .csv"
    )


def read_sources(
    paths: list[str | Path], icao: str | None = None, runways: str | Path | None = None
) -> list[AirportParts]:
    """Read every source file; the CSV tables are filtered to the airport the other files name.
    runways: a file whose runway data alone is taken, before every other file's (see runway_parts)."""
    from taxitest.airport.airportsdata import read_airportsdata
    from taxitest.airport.apt_dat import read_apt_dat
    from taxitest.airport.groundnet import read_groundnet
    from taxitest.airport.ourairports import read_ourairports_runways

    paths = [Path(p) for p in paths]
    formats = [source_format(p) for p in paths]
    for p, f in zip(paths, formats):
        if f == "geojson":
            raise InputError(f"{p}: is already a taxitest airport file; import reads source formats only")
    readers = {"groundnet": read_groundnet, "apt.dat": read_apt_dat}
    parts = {p: readers[f](p) for p, f in zip(paths, formats) if f in readers}
    icao = icao or next((x.icao for x in parts.values() if x.icao), None)
    for p, f in zip(paths, formats):
        if f == "runways":
            parts[p] = read_ourairports_runways(p, icao)
        elif f == "reference":
            parts[p] = read_airportsdata(p, icao)
    found = [parts[p] for p in paths]
    if runways is not None:
        found.insert(0, runway_parts(Path(runways), icao))
    return found


def runway_parts(path: Path, icao: str | None) -> AirportParts:
    """The runways of one file (an OurAirports runways.csv, or an apt.dat's rows 100), and nothing else
    of it: --runways adds runway data to a groundnet, which has none."""
    from taxitest.airport.apt_dat import read_apt_dat
    from taxitest.airport.ourairports import read_ourairports_runways

    kind = source_format(path)
    if kind == "runways":
        parts = read_ourairports_runways(path, icao)
    elif kind == "apt.dat":
        parts = read_apt_dat(path)
    else:
        raise InputError(
            f"{path}: --runways takes an OurAirports runways.csv or an X-Plane apt.dat; this is a {kind} file"
        )
    if not parts.runways:
        raise InputError(f"{path}: --runways: no runway (apt.dat row 100) in the file")
    return AirportParts(source=f"{parts.source} (runways only)", kind="runways", runways=parts.runways)


def import_airport(paths: list[str | Path], icao: str | None = None, name: str | None = None,
                   runways: str | Path | None = None) -> Airport:
    """Run the importers on source files and combine them into one Airport (runways: see read_sources)."""
    from taxitest.airport.combine import combine

    return combine(read_sources(paths, icao, runways), icao=icao, name=name)


def looks_like_path(spec: str) -> bool:
    """Whether an airport argument is a path rather than a name: a folder separator or a known suffix."""
    return "/" in spec or "\\" in spec or spec.lower().endswith(SUFFIXES) or ".dat" in spec.lower()


def load_airport(spec: str) -> Airport:
    """An airport by path (.geojson, .apt.dat, groundnet .xml) or by name (see taxitest.resources):
    NAME.geojson in the working folder, in TAXITEST_PATH, then the bundled airports ("KLAF"). A .geojson
    file's positions come from the positions cache when it was read before (taxitest.airport.positions)."""
    path = Path(spec)
    if path.exists() or looks_like_path(spec):
        airport = read_geojson_cached(path)[0] if source_format(path) == "geojson" else import_airport([path])
    else:
        path = find_named(spec, "airports", ".geojson")
        airport = None if path is None else read_geojson_cached(path)[0]
    if airport is not None:
        airport.file = str(path.resolve())
        return airport
    known = known_names("airports", ".geojson")
    hint = nearest_choice(spec.upper(), known)
    more = f"did you mean {hint!r}?" if hint else f"the airports are {', '.join(known) or '(none)'}"
    raise InputError(f"airport {spec!r}: no such file and no {spec.upper()}.geojson in {searched('airports')}; {more}")
