"""Load an airport from what a user types: a name under airports/, or a path to a source file.

Formats are told apart by suffix and, failing that, by the first bytes of the file:
.geojson/.json (the project's file), .xml (FlightGear groundnet), .dat (X-Plane apt.dat),
.csv (OurAirports runways.csv or an airportsdata table).
"""

from __future__ import annotations

from pathlib import Path

from taxitest.airport.airportsdata import is_airportsdata_csv, read_airportsdata
from taxitest.airport.apt_dat import read_apt_dat
from taxitest.airport.combine import combine
from taxitest.airport.geojson_file import read_geojson
from taxitest.airport.groundnet import read_groundnet
from taxitest.airport.model import Airport
from taxitest.airport.ourairports import is_runways_csv, read_ourairports_runways
from taxitest.airport.parts import AirportParts
from taxitest.errors import InputError, nearest_choice

AIRPORTS_DIR = Path(__file__).resolve().parents[2] / "airports"  # the repository's airports/ folder


def source_format(path: Path) -> str:
    """'geojson', 'groundnet', 'apt.dat', 'runways' or 'reference' for a file, from suffix and content."""
    name = path.name.lower()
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
        header = first.splitlines()[0] if first else ""
        if is_runways_csv(header):
            return "runways"
        if is_airportsdata_csv(header):
            return "reference"
    raise InputError(
        f"{path}: unknown airport file format; expected .geojson, a FlightGear groundnet .xml, "
        "an X-Plane apt.dat, an OurAirports runways.csv or an airportsdata .csv"
    )


def read_sources(paths: list[str | Path], icao: str | None = None) -> list[AirportParts]:
    """Read every source file; the CSV tables are filtered to the airport the other files name."""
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
    return [parts[p] for p in paths]


def import_airport(paths: list[str | Path], icao: str | None = None, name: str | None = None) -> Airport:
    """Run the importers on source files and combine them into one Airport."""
    return combine(read_sources(paths, icao), icao=icao, name=name)


def load_airport(spec: str) -> Airport:
    """An airport by name under airports/ ("KLAF") or by path to a .geojson, .apt.dat or groundnet .xml."""
    path = Path(spec)
    if path.is_file():
        if source_format(path) == "geojson":
            return read_geojson(path)
        return import_airport([path])
    named = AIRPORTS_DIR / f"{spec.upper()}.geojson"
    if "/" not in spec and "\\" not in spec and named.is_file():
        return read_geojson(named)
    known = sorted(p.stem for p in AIRPORTS_DIR.glob("*.geojson"))
    hint = nearest_choice(spec.upper(), known)
    more = f"did you mean {hint!r}?" if hint else f"the airports are {', '.join(known) or '(none)'}"
    raise InputError(f"airport {spec!r}: no such file and no airports/{spec.upper()}.geojson; {more}")
