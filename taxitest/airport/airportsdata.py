"""Reader for one airport's row in the airportsdata CSV: name, reference point and elevation."""

from __future__ import annotations

from pathlib import Path

from taxitest.airport.checks import reference_problem
from taxitest.airport.parts import AirportParts, file_digest, open_csv_table
from taxitest.errors import InputError
from taxitest.units import FT

REQUIRED = ("icao", "name", "elevation", "lat", "lon")


def is_airportsdata_csv(header: str) -> bool:
    """Whether a CSV header line looks like the airportsdata package's table."""
    names = [c.strip().strip('"') for c in header.split(",")]
    return all(c in names for c in REQUIRED)


def read_airportsdata(path: str | Path, icao: str | None = None) -> AirportParts:
    """The airport reference point [deg], elevation [ft -> m] and name of one airport."""
    path = Path(path)
    label = path.name
    data, reader = open_csv_table(path, REQUIRED, "an airportsdata CSV")
    rows = [(reader.line_num, r) for r in reader if icao is None or (r.get("icao") or "").upper() == icao.upper()]
    if len(rows) != 1:
        raise InputError(f"{label}: {len(rows)} rows match airport {icao or '(any)'}; expected exactly one")
    line, row = rows[0]
    values = {}
    for column in ("elevation", "lat", "lon"):
        try:
            values[column] = float((row[column] or "").strip())
        except ValueError:
            raise InputError(f"{label}: line {line}: column {column} = {row[column]!r}; expected a number") from None
    problem = reference_problem(values["lat"], values["lon"], values["elevation"] * FT)
    if problem:
        raise InputError(f"{label}: line {line}: {problem} (columns lat, lon, elevation [ft])")
    return AirportParts(
        kind="reference",
        source=f"{label} (airportsdata, sha256 {file_digest(data)}): reference point and elevation of {row['icao']}",
        icao=row["icao"].upper(),
        name=row["name"].strip(),
        ref_lat=values["lat"],
        ref_lon=values["lon"],
        elevation_m=values["elevation"] * FT,
    )
