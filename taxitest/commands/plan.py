"""`taxitest plan AIRPORT --from NAME --to NAME`: the shortest turn-feasible route, as a summary or JSON,
with optional plots of the route and of the undirected and turn-feasible graphs."""

from __future__ import annotations

import json
from pathlib import Path

from taxitest.errors import InputError


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("plan", help="plan a turn-feasible taxi route between two named places")
    p.add_argument("airport", metavar="AIRPORT",
                   help="a name (NAME.geojson in the working folder, $TAXITEST_PATH or the bundled airports) "
                        "or a .geojson/.apt.dat/.xml path")
    p.add_argument("--from", dest="start", required=True, metavar="PLACE",
                   help="start: a stand or node name, a runway end ('28', 'RWY 28L') or a node id ('id:103')")
    p.add_argument("--to", dest="goal", required=True, metavar="PLACE", help="goal, written like --from")
    p.add_argument("--aircraft", metavar="NAME",
                   help="aircraft descriptor NAME.toml (working folder, $TAXITEST_PATH, bundled; default c172p)")
    p.add_argument("--turn-radius", type=float, metavar="M",
                   help="fillet radius q [m] (with --max-turn, instead of --aircraft)")
    p.add_argument("--max-turn", type=float, metavar="DEG", help="largest heading change at a node [deg]")
    p.add_argument("--allow-runway", action="append", default=[], metavar="NAME",
                   help="a runway the route may run along besides those of its ends (repeatable, e.g. 10/28)")
    p.add_argument("--json", action="store_true", help="print the route as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the route and its reference trajectory")
    p.add_argument("--plot-graphs", metavar="DIR",
                   help="draw the undirected graph and the turn-feasible graph into DIR")
    p.set_defaults(func=run)


def limits(args) -> tuple[float, float, str]:
    """(turn radius [m], max turn [deg], label) from --aircraft or --turn-radius/--max-turn."""
    from taxitest.aircraft import load_aircraft
    from taxitest.scenario.schema import MAX_TURN_RANGE_DEG, TURN_RADIUS_RANGE_M

    manual = args.turn_radius is not None or args.max_turn is not None
    if manual and args.aircraft:
        raise InputError("--aircraft and --turn-radius/--max-turn exclude each other; give one or the other")
    if manual:
        if args.turn_radius is None or args.max_turn is None:
            raise InputError(
                "--turn-radius and --max-turn go together; give both (e.g. --turn-radius 12 --max-turn 120)"
            )
        (r_low, r_high), (t_low, t_high) = TURN_RADIUS_RANGE_M, MAX_TURN_RANGE_DEG
        if not r_low <= args.turn_radius <= r_high:  # NaN fails too
            raise InputError(f"--turn-radius {args.turn_radius:g}: expected a radius from {r_low:g} to {r_high:g} m "
                             "(as route.turn_radius)")
        if not t_low <= args.max_turn <= t_high:
            raise InputError(f"--max-turn {args.max_turn:g}: expected a turn from {t_low:g} to {t_high:g}° "
                             "(as route.max_turn_deg)")
        return args.turn_radius, args.max_turn, f"q = {args.turn_radius:g} m, max turn {args.max_turn:g}°"
    aircraft = load_aircraft(args.aircraft or "c172p")
    r = aircraft.routing
    return r.turn_radius_m, r.max_turn_deg, f"{aircraft.name} (q = {r.turn_radius_m:g} m, max turn {r.max_turn_deg:g}°)"


def pushback_radius(args) -> float | None:
    """The aircraft's [routing] pushback_radius_m (None with --turn-radius/--max-turn: the turn radius)."""
    from taxitest.aircraft import load_aircraft

    if args.turn_radius is not None or args.max_turn is not None:
        return None
    return load_aircraft(args.aircraft or "c172p").routing.pushback_radius_m


def summary(route, vehicle: str) -> str:
    lines = [
        f"route {route.start} → {route.goal} for {vehicle}: {route.length_m:.0f} m, {len(route.nodes)} nodes, "
        f"largest turn {route.max_turn_taken_deg:.0f}°",
        "  " + " → ".join(route.names),
    ]
    for m in route.manoeuvres:
        lines.append(f"  stand manoeuvre: {m}")
    if route.why:
        lines.append(f"  differs from the shortest undirected path: {route.why}")
    else:
        lines.append("  it is the shortest undirected path")
    return "\n".join(lines)


def run(args) -> int:
    from taxitest.airport.loading import load_airport
    from taxitest.routing import RoutePlanner

    if args.plot:
        from taxitest.plotting.airport_plots import check_figure_path

        check_figure_path(args.plot, "--plot")
    if args.plot_graphs and Path(args.plot_graphs).exists() and not Path(args.plot_graphs).is_dir():
        raise InputError(f"--plot-graphs {args.plot_graphs}: is a file; expected a folder for the graph figures")
    q, max_turn, vehicle = limits(args)
    airport = load_airport(args.airport)
    planner = RoutePlanner(airport, q, max_turn, pushback_radius_m=pushback_radius(args))
    route = planner.plan(args.start, args.goal, allow_runways=set(args.allow_runway))
    if args.json:
        doc = {"airport": airport.icao, "vehicle": vehicle, **route.to_dict()}
        print(json.dumps(doc, indent=2, ensure_ascii=False))
    else:
        print(summary(route, vehicle))
    if args.plot or args.plot_graphs:
        from taxitest.plotting import airport_plots

        if args.plot:
            airport_plots.save_route_plot(airport, route, Path(args.plot))
        if args.plot_graphs:
            out = Path(args.plot_graphs)
            out.mkdir(parents=True, exist_ok=True)
            airport_plots.save_undirected_graph_plot(airport, out / f"{airport.icao}_graph.png")
            airport_plots.save_turn_graph_plot(airport, planner.graph, out / f"{airport.icao}_turn_graph.png")
    return 0
