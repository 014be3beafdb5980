"""`taxitest run SCENARIO.toml`: run a scenario headless and write its results folder.

Exit codes: 0 reached the goal safely; 1 finished but violated a safety condition, missed the goal or
stopped early; 2 bad input.
"""

from __future__ import annotations

import sys
from pathlib import Path

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED


def add_parser(sub):
    p = sub.add_parser("run", help="run a scenario file headless and write results/<name>/")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--out", help="results folder (default results/<scenario name>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set controller.horizon=30 (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    try:
        from taxitest.mavlink.cli_options import add_stream_arguments
    except ModuleNotFoundError:
        add_stream_arguments = None
    if add_stream_arguments is not None:
        add_stream_arguments(p)
    p.set_defaults(func=main)


def main(args) -> int:
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out_dir = Path(args.out) if args.out else Path("results") / scenario.name
    sinks, pacer = _streams(args)
    try:
        result = run_scenario(scenario, out_dir, sinks=sinks, pacer=pacer, plots=False if args.no_plots else None)
    except BaseException:
        for sink in sinks:  # started sinks were closed by the run; these never started
            sink.close()
        raise
    m, o = result.metrics, result.outcome
    print(f"{scenario.name}: {o.status} at t = {o.stopped_at:.1f} s" + (f" ({o.reason})" if o.reason else ""))
    print(
        f"  cross-track rms {_f(m['rms_cross_track_m'])} m, max {_f(m['max_cross_track_m'])} m; "
        f"min h_ref {_f(m['min_h_ref'])}, min h_obs {_f(m['min_h_obs'])}; "
        f"violation {m['time_in_violation_s']:.2f} s; solve median {_f(m['solve_ms_median'])} ms; "
        f"{_f(m['real_time_factor'], 1)}x real time"
    )
    print(f"  results in {out_dir}/ (log.csv, metrics.json, scenario.toml, plots)")
    if o.status == "error":
        print(f"taxitest: the run stopped at t = {o.stopped_at:.2f} s: {o.reason} (details in {out_dir}/error.txt)",
              file=sys.stderr)
    return EXIT_OK if result.ok else EXIT_RUN_FAILED


def _streams(args):
    try:
        from taxitest.mavlink.cli_options import streams_from_args
    except ModuleNotFoundError:
        return (), None
    return streams_from_args(args)


def _f(v, digits: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"
