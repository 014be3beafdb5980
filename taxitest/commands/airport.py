"""`taxitest airport import|show`: make the project's airport file from real data, and list its names."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from taxitest.airport.checks import ICAO
from taxitest.errors import InputError


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("airport", help="import airport data; list an airport's named nodes")
    sub = parser.add_subparsers(dest="airport_command", required=True, parser_class=type(parser))

    imp = sub.add_parser(
        "import",
        help="combine groundnet.xml / apt.dat / OurAirports runways.csv / airportsdata .csv into one GeoJSON",
    )
    imp.add_argument("files", nargs="+", metavar="FILE", help="source files; exactly one holds the taxi network")
    imp.add_argument("--out", required=True, metavar="FILE.geojson", help="the airport file to write")
    imp.add_argument("--icao", help="airport code (default: from the files)")
    imp.add_argument("--name", help="airport name (default: from the files)")
    imp.add_argument("--runways", metavar="FILE",
                     help="take the runways from FILE (an OurAirports runways.csv or an X-Plane apt.dat with runway "
                          "rows 100), before any other file's; a groundnet has none")
    imp.set_defaults(func=run_import)

    show = sub.add_parser("show", help="list the nodes of an airport: kind, name, id")
    show.add_argument("airport", metavar="AIRPORT",
                      help="a name (NAME.geojson in the working folder, $TAXITEST_PATH or the bundled airports) "
                           "or a .geojson/.apt.dat/.xml path")
    show.add_argument("--all", action="store_true",
                      help="list every node, not only stands, runway and hold-short nodes")
    show.set_defaults(func=run_show)


def summary(airport) -> str:
    """One line: counts of nodes, edges, runways and stands."""
    derived = sum(1 for e in airport.edges if e.derived)
    return (
        f"{airport.icao}: {len(airport.nodes)} nodes, {len(airport.edges)} edges ({derived} derived), "
        f"{len(airport.runways)} runways, {len(airport.stands())} stands"
    )


def run_import(args) -> int:
    from taxitest.airport.geojson_file import write_geojson
    from taxitest.airport.loading import import_airport

    if args.icao is not None and not ICAO.match(args.icao):
        raise InputError(f"--icao {args.icao!r}: expected an airport code of 1 to 16 letters, digits, '-' or '_'")
    out = Path(args.out)
    if out.suffix.lower() not in (".geojson", ".json"):
        raise InputError(f"--out {args.out}: expected a .geojson file name")
    airport = import_airport(args.files, icao=args.icao, name=args.name, runways=args.runways)
    write_geojson(airport, out)
    print(f"{summary(airport)} -> {args.out}")
    return 0


def run_show(args) -> int:
    from taxitest.airport.loading import load_airport
    from taxitest.airport.model import NodeKind

    airport = load_airport(args.airport)
    print(f"{airport.name} ({summary(airport)})")
    kinds = Counter(n.kind.value for n in airport.nodes.values())
    print("kinds: " + ", ".join(f"{k} {c}" for k, c in sorted(kinds.items())))
    listed = [n for n in airport.nodes.values() if args.all or n.kind != NodeKind.INTERSECTION]
    order = {k: i for i, k in enumerate(NodeKind)}
    width = max((len(n.name) for n in listed), default=4)
    for n in sorted(listed, key=lambda n: (order[n.kind], n.name)):
        print(f"{n.kind.value:<12} {n.name:<{width}}  id {n.id}")
    return 0
