"""OurAirports runways.csv reader: runway ends with elevation, heading and displaced threshold.

The real runways.csv holds every airport of the world; pass icao to pick one. Feet become metres
here. Closed runways and runways without end coordinates are left out.
"""

from __future__ import annotations

import math
from pathlib import Path

from taxitest.airport.checks import runway_length_problem
from taxitest.airport.model import Runway, RunwayEnd
from taxitest.airport.parts import AirportParts, file_digest, open_csv_table
from taxitest.errors import InputError, warn_input
from taxitest.units import FT

_END_COLUMNS = ("ident", "latitude_deg", "longitude_deg", "elevation_ft", "heading_degT", "displaced_threshold_ft")
REQUIRED = ("airport_ident", "width_ft", "closed") + tuple(f"{p}_{c}" for p in ("le", "he") for c in _END_COLUMNS)


def is_runways_csv(header: str) -> bool:
    """Whether a CSV header line looks like OurAirports runways.csv."""
    return "le_ident" in header and "he_ident" in header


def read_ourairports_runways(path: str | Path, icao: str | None = None) -> AirportParts:
    """Runways of one airport from an OurAirports runways.csv. No icao: the file must hold one airport."""
    path = Path(path)
    label = path.name
    data, reader = open_csv_table(path, REQUIRED, "an OurAirports runways.csv")
    rows = []
    for row in reader:
        line = reader.line_num
        if None in row or any(row[c] is None for c in REQUIRED):
            found = len(row) - 1 if None in row else "too few"
            raise InputError(
                f"{label}: line {line}: row has {found} fields; expected {len(reader.fieldnames)} (truncated?)"
            )
        rows.append((line, row))
    idents = sorted({r["airport_ident"].upper() for _, r in rows})
    if icao is None:
        if len(idents) != 1:
            raise InputError(f"{label}: holds runways of {len(idents)} airports; name the airport (--icao)")
        icao = idents[0]
    icao = icao.upper()
    runways, skipped = [], 0
    for line, row in rows:
        if row["airport_ident"].upper() != icao:
            continue
        if row["closed"].strip() == "1" or not row["le_latitude_deg"].strip() or not row["he_latitude_deg"].strip():
            skipped += 1
            continue
        ends = tuple(_end(label, line, row, p) for p in ("le", "he"))
        name = f"{ends[0].ident}/{ends[1].ident}"
        width_ft = _number(label, line, row, "width_ft", optional=True)
        if width_ft is not None and width_ft < 0:
            raise InputError(f"{label}: line {line}: runway {name}: width_ft = {width_ft:g}; expected a width ≥ 0 ft")
        if width_ft == 0:  # OurAirports writes 0 for a width nobody entered
            warn_input(f"{label}: line {line}: runway {name}: width_ft = 0 read as unknown")
            width_ft = None
        _check_length(label, line, name, ends)
        runways.append(Runway(name, None if width_ft is None else width_ft * FT, ends))
    if not runways:
        raise InputError(f"{label}: no open runway with coordinates for airport {icao}")
    note = f"; {skipped} closed or unplaced left out" if skipped else ""
    return AirportParts(
        kind="runways",
        source=f"{label} (OurAirports runways.csv, sha256 {file_digest(data)}): {len(runways)} runways of {icao}{note}",
        icao=icao,
        runways=runways,
    )


def _number(label: str, line: int, row: dict, column: str, optional: bool = False) -> float | None:
    text = row[column].strip()
    if not text and optional:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InputError(f"{label}: line {line}: column {column} = {text!r}; expected a finite number")
    return value


def _check_length(label: str, line: int, name: str, ends) -> None:
    """A runway whose ends coincide (or lie farther apart than any runway) is refused."""
    from pyproj import Geod

    _, _, length = Geod(ellps="WGS84").inv(ends[0].lon, ends[0].lat, ends[1].lon, ends[1].lat)
    problem = runway_length_problem(float(length))
    if problem:
        raise InputError(f"{label}: line {line}: runway {name} {problem}")
    for end in ends:
        if not 0 <= end.displaced_threshold_m < length:
            raise InputError(f"{label}: line {line}: runway end {end.ident}: displaced threshold "
                             f"{end.displaced_threshold_m:g} m; expected 0 ≤ d < the runway's {length:.0f} m")
        if end.heading_deg is not None and not 0 <= end.heading_deg <= 360:
            raise InputError(f"{label}: line {line}: runway end {end.ident}: heading_degT = {end.heading_deg:g}; "
                             "expected 0 to 360 degrees")


def _end(label: str, line: int, row: dict, prefix: str) -> RunwayEnd:
    lat = _number(label, line, row, f"{prefix}_latitude_deg")
    lon = _number(label, line, row, f"{prefix}_longitude_deg")
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise InputError(f"{label}: line {line}: {prefix} end ({lat}, {lon}) is not a latitude/longitude in degrees")
    elevation = _number(label, line, row, f"{prefix}_elevation_ft", optional=True)
    heading = _number(label, line, row, f"{prefix}_heading_degT", optional=True)
    displaced = _number(label, line, row, f"{prefix}_displaced_threshold_ft", optional=True)
    return RunwayEnd(
        row[f"{prefix}_ident"].strip(),
        lat,
        lon,
        None if elevation is None else elevation * FT,
        heading,
        0.0 if displaced is None else displaced * FT,
    )
