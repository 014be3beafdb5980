"""`taxitest run SCENARIO.toml`: run a scenario headless and write its results folder.

Exit codes: 0 reached the goal safely; 1 finished but violated a safety condition, missed the goal,
stopped early (a value not finite, a full disk: status io_error, Ctrl-C or SIGTERM); 2 bad input.
`--check` reads and builds everything (airport, route, reference, obstacles, plant, controller) and
writes nothing: exit 0 when the scenario would run. A scenario with traffic exits 1 when any aircraft
breaks a condition or any pair its separation; with --mavlink/--tlog every aircraft streams as its own
system (ids from --mavlink-sysid on) and the ego reports the others as ADSB_VEHICLE traffic.
"""

from __future__ import annotations

import sys

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED, InputError


def add_parser(sub):
    p = sub.add_parser("run", help="run a scenario file headless and write results/<name>/")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--out", help="results folder (default results/<scenario name>, made safe as one folder name)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set controller.horizon=30 (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--check", action="store_true",
                   help="read and build the scenario (airport, route, plant, controller) without running it; "
                        "writes nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    try:
        from taxitest.mavlink.cli_options import add_stream_arguments
    except ModuleNotFoundError:
        add_stream_arguments = None
    if add_stream_arguments is not None:
        add_stream_arguments(p)
    p.set_defaults(func=main)


def main(args) -> int:
    from pathlib import Path

    from taxitest.experiment import check_scenario, run_scenario
    from taxitest.results_folder import check_not_inside, default_out_dir
    from taxitest.scenario import load_scenario

    _check_streams(args)  # before the (slower) build; `--check` refuses what the run would refuse
    scenario = load_scenario(args.scenario, args.overrides)
    if args.check:
        _check_traffic_streams(args, scenario)
        print(check_scenario(scenario))
        return EXIT_OK
    if args.out is not None and not args.out.strip():
        raise InputError(f"--out {args.out!r}: is empty; expected a folder for the results")
    out_dir = Path(args.out) if args.out else default_out_dir(scenario.name)
    check_not_inside(out_dir, args.scenario)
    telemetry = None
    if scenario.traffic is not None:  # every aircraft its own MAVLink system on the same links
        sinks, pacer = [], _pacer(args)
        telemetry = _traffic_telemetry(args, scenario)
    else:
        sinks, pacer = _streams(args)
    try:
        result = run_scenario(scenario, out_dir, sinks=sinks, pacer=pacer, plots=False if args.no_plots else None,
                              progress=False if args.quiet else None, telemetry=telemetry)
    except BaseException:
        for sink in sinks:  # started sinks were closed by the run; these never started
            sink.close()
        if telemetry is not None:
            telemetry.close()
        raise
    code = EXIT_OK if result.ok else EXIT_RUN_FAILED
    try:
        _report(scenario, result, out_dir)
    except BrokenPipeError:  # the reader went away: the verdict still decides the exit code
        pass
    return code


def _report(scenario, result, out_dir):
    m, o = result.metrics, result.outcome
    reason = " ".join(o.reason.split())
    print(f"{scenario.name}: {o.status} at t = {o.stopped_at:.1f} s" + (f" ({reason})" if reason else ""))
    h_obs = _f(m["min_h_obs"]) if m["obstacles"] else "none (no obstacles)"
    print(
        f"  cross-track rms {_f(m['rms_cross_track_m'])} m, max {_f(m['max_cross_track_m'])} m; "
        f"min h_ref {_f(m['min_h_ref'])}, min h_obs {h_obs}; "
        f"violation {m['time_in_violation_s']:.2f} s; solve median {_f(m['solve_ms_median'])} ms; "
        f"{_f(m['real_time_factor'], 1)}x real time"
    )
    if "traffic" in m:
        _report_traffic(m)
    print(f"  verdict: {result.verdict()}")
    from taxitest.results_folder import RUN_FILES

    written = [name for name in RUN_FILES if (out_dir / name).exists()]  # what this run wrote (the folder is cleared)
    if "traffic" in m:  # and the traffic files (an earlier run's are cleared too)
        from taxitest.traffic.files import TRAFFIC_FILES

        written += [name for name in TRAFFIC_FILES if (out_dir / name).exists()]
        written += [f"traffic/{p.name}" for p in sorted((out_dir / "traffic").glob("*.csv"))]
    print(f"  results in {out_dir}/ ({', '.join(written) or 'nothing'})")
    if o.status in ("error", "io_error"):
        details = f" (details in {out_dir}/error.txt)" if o.traceback and o.status == "error" else ""
        print(f"taxitest: the run stopped at t = {o.stopped_at:.2f} s: {o.status}: {reason}{details}", file=sys.stderr)


def _check_streams(args):
    try:
        from taxitest.mavlink.cli_options import check_stream_args
    except ModuleNotFoundError:
        return
    check_stream_args(args)


def _report_traffic(m: dict) -> None:
    """One line per other aircraft, the closest pair and the planned holds."""
    for name, a in m["traffic"].items():
        print(f"  {name}: {a['status']} at t = {a['stopped_at_s']:.1f} s; max cross-track "
              f"{_f(a['max_cross_track_m'])} m, min h_ref {_f(a['min_h_ref'])}; "
              f"violation {a['time_in_violation_s']:.2f} s")
    pairs = m.get("separation", {})
    if pairs:
        pair, rec = min(pairs.items(), key=lambda kv: -1e9 if kv[1]["margin_m"] is None else kv[1]["margin_m"])
        print(f"  least separation {_f(rec['min_distance_m'])} m ({pair}, Δ {rec['safe_distance_m']:.1f} m); "
              f"holds planned: {len(m['resolution']['holds'])}, conflicts left to the barriers: "
              f"{len(m['resolution']['unresolved'])}")


def _pacer(args):
    try:
        from taxitest.mavlink.cli_options import pacer_from_args
    except ModuleNotFoundError:
        return None
    return pacer_from_args(args)


def _check_traffic_streams(args, scenario) -> None:
    """`--check` refuses the system ids a traffic run would: one per aircraft from --mavlink-sysid on."""
    if scenario.traffic is None or (not getattr(args, "mavlink", None) and getattr(args, "tlog", None) is None):
        return
    from taxitest.traffic.telemetry import check_system_ids

    check_system_ids(args.mavlink_sysid, 1 + len(scenario.traffic.aircraft))


def _traffic_telemetry(args, scenario):
    """A TrafficTelemetry for --mavlink/--tlog on a scenario with traffic (None without them)."""
    if not getattr(args, "mavlink", None) and getattr(args, "tlog", None) is None:
        return None
    from taxitest.aircraft import load_aircraft
    from taxitest.traffic.telemetry import make_traffic_telemetry

    aircraft = [("ego", load_aircraft(scenario.aircraft).wingspan_m)]
    aircraft += [(a.name, load_aircraft(a.aircraft).wingspan_m) for a in scenario.traffic.aircraft]
    return make_traffic_telemetry(args.mavlink, args.tlog, aircraft, [v.name for v in scenario.traffic.vehicles],
                                  system_id=args.mavlink_sysid, component_id=args.mavlink_compid,
                                  rates=dict(args.mavlink_rate), allow_remote=args.allow_remote)


def _streams(args):
    try:
        from taxitest.mavlink.cli_options import streams_from_args
    except ModuleNotFoundError:
        return (), None
    return streams_from_args(args)


def _f(v, digits: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"
