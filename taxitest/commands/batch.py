"""`taxitest batch SCENARIO... --out DIR`: run many scenario files headless, one results folder each,
and write a summary table (summary.csv and summary.md) of their metrics.

Bad input in one scenario is reported with its file and the batch goes on; a failed run says why in
one line; the exit code is the worst of the runs (2 bad input, 1 a failed or unsafe run, 0 all reached
their goal safely). Ctrl-C or SIGTERM stops the batch after the run it interrupts (that run keeps its
log and metrics), wherever it arrives (building, running, plotting), and writes the summary of the runs
so far; exit 1. A batch removes an earlier batch's summary from its folder first. The batch holds the lock on its
--out folder, and each run on its own out/<name>/ (taxitest.results_folder).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from taxitest.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED, InputError, RunFault

SUMMARY_KEYS = (
    "scenario", "plant", "controller", "aircraft", "status", "reached_goal", "safe", "time_to_goal_s",
    "rms_cross_track_m", "max_cross_track_m", "min_h_ref", "obstacles", "min_h_obs", "nonfinite_barrier_steps",
    "time_in_violation_s",
    "infeasible_steps", "cbf_active_steps", "control_effort_force", "control_effort_torque",
    "solve_ms_median", "solve_ms_p95", "real_time_factor",
)


def add_parser(sub):
    p = sub.add_parser("batch", help="run several scenario files and summarise their metrics")
    p.add_argument("scenarios", nargs="+", help="scenario files (TOML)")
    p.add_argument("--out", default="results/batch", help="folder for the runs and the summary (default results/batch)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override applied to every scenario (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="skip the per-run plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                   help="run N at a time on a local Dask cluster of N worker processes (default 1: one after another)")
    p.set_defaults(func=main)


SUMMARY_FILES = ("summary.csv", "summary.md")


def main(args) -> int:
    from taxitest.results_folder import ResultsFolder

    if not args.out.strip():
        raise InputError(f"--out {args.out!r}: is empty; expected a folder for the runs and the summary")
    with ResultsFolder(Path(args.out)) as folder:
        folder.clear(SUMMARY_FILES)  # an earlier batch's summary must not pass for this one's
        return _batch(args, folder.path)


def _batch(args, out: Path) -> int:
    from taxitest.results_folder import folder_name
    from taxitest.scenario import load_scenario

    worst = EXIT_OK
    rows: list[dict] = []
    seen: dict[str, str] = {}
    loaded = []
    for path in args.scenarios:
        try:
            scenario = load_scenario(path, args.overrides)
            folder = folder_name(scenario.name)
            if folder in seen:
                raise InputError(f"{path}: key name: {scenario.name!r} is also the name of {seen[folder]}; "
                                 f"expected a name of its own (each run gets out/<name>/)")
            seen[folder] = path
        except InputError as exc:
            print(f"taxitest: error: {exc}", file=sys.stderr)
            worst = EXIT_BAD_INPUT
            continue
        loaded.append((path, scenario, folder))
    total, i = len(loaded), 0
    try:
        for i, (scenario, result) in enumerate(_results(loaded, out, args), 1):
            if isinstance(result, (InputError, RunFault)):  # a RunFault: e.g. a plot that cannot be written
                print(f"taxitest: error: {result}", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT if isinstance(result, InputError) else EXIT_RUN_FAILED)
                continue
            m = result.metrics
            rows.append({k: m.get(k) for k in SUMMARY_KEYS})
            when = f" ({result.outcome.status}, t = {result.outcome.stopped_at:.1f} s)" if result.ok else ""
            print(f"{scenario.name}: {result.verdict()}{when}")
            if not result.ok and worst == EXIT_OK:
                worst = EXIT_RUN_FAILED
            if result.outcome.status == "interrupted":
                print(f"taxitest: batch stopped after run {i}/{total}: {result.outcome.reason}", file=sys.stderr)
                worst = max(worst, EXIT_RUN_FAILED)
                break
    except KeyboardInterrupt as exc:  # while a run was built or plotted: stop, keep the summary so far
        done = getattr(exc, "result", None)
        if done is not None:
            rows.append({k: done.metrics.get(k) for k in SUMMARY_KEYS})
        print(f"taxitest: batch stopped at run {i + 1}/{total}: {str(exc) or 'interrupted'}", file=sys.stderr)
        worst = max(worst, EXIT_RUN_FAILED)
    _summary(out, rows)
    return worst


def _summary(out: Path, rows: list[dict]) -> None:
    """summary.csv and summary.md of the runs that ran (nothing when none did)."""
    from taxitest.commands.compare import table
    from taxitest.interrupts import deferred

    if not rows:
        return
    with deferred():  # a second Ctrl-C does not cut the summary short
        with open(out / "summary.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=SUMMARY_KEYS)
            writer.writeheader()
            writer.writerows(rows)
        md = table([(r["scenario"], r) for r in rows], markdown=True)
        (out / "summary.md").write_text(md + "\n")
    print(table([(r["scenario"], r) for r in rows], markdown=False))
    print(f"summary: {out / 'summary.csv'}, {out / 'summary.md'}")


def _results(loaded, out: Path, args):
    """(scenario, RunResult or InputError) in the order of the files: here one by one, or on the campaign
    executor with -j N."""
    plots = False if args.no_plots else None
    if args.jobs < 1:
        raise InputError(f"-j {args.jobs}: expected at least 1")
    if args.jobs > 1:
        from taxitest.campaign.parallel import run_scenarios

        yield from run_scenarios(loaded, out, args.jobs, plots)
        return
    from taxitest.experiment import run_scenario

    for i, (_, scenario, folder) in enumerate(loaded, 1):
        try:
            yield scenario, run_scenario(scenario, out / folder, plots=plots, progress=False if args.quiet else None,
                                         label=f"run {i}/{len(loaded)} {scenario.name}")
        except (InputError, RunFault) as exc:
            yield scenario, exc
