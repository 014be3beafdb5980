"""`taxitest batch SCENARIO... --out DIR`: run many scenario files headless, one results folder each,
and write a summary table (summary.csv and summary.md) of their metrics.

Each scenario says what it expects of its run (key `expect`: "safe", the default, "unsafe" or "no_goal"),
so a documented failure is a finding, not a broken batch. Bad input in one scenario is reported with its
file and the batch goes on; a failed run says why in one line, and whether that was expected. The exit
code is 2 if any scenario was bad input, else 1 if any run's outcome was not the one its scenario
expects (each named at the end) or the batch was interrupted, else 0. Ctrl-C or SIGTERM stops the batch
after the run it interrupts (that run keeps its log and metrics), wherever it arrives (building,
running, plotting), and writes the summary of the runs so far. A batch removes an earlier batch's summary
from its folder first. The batch holds the lock on its --out folder, and each run on its own
out/<name>/ (taxitest.results_folder).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

from taxitest.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED, InputError, RunFault
from taxitest.metrics import is_safe

SUMMARY_KEYS = (
    "scenario", "plant", "controller", "aircraft", "status", "reached_goal", "safe", "time_to_goal_s",
    "rms_cross_track_m", "max_cross_track_m", "min_h_ref", "obstacles", "min_h_obs", "nonfinite_barrier_steps",
    "time_in_violation_s",
    "infeasible_steps", "applied_slack_steps", "cbf_active_steps", "control_effort_force", "control_effort_torque",
    "solve_ms_median", "solve_ms_p95", "real_time_factor",
    "horizon", "solver", "sqp_iterations", "observer_gain", "force_min", "force_max", "max_along_track_lead_m",
    "iterations_median", "iterations_max", "expect", "outcome",
)
# the summary table: (heading, key of a summary row)
TABLE_COLUMNS = (
    ("run", None), ("plant", "plant"), ("controller", "controller_setting"), ("N", "horizon"),
    ("observer", "observer_gain"), ("u_F [N]", "force_bounds"), ("goal", "reached_goal"),
    ("rms xtrack [m]", "rms_cross_track_m"), ("max xtrack [m]", "max_cross_track_m"),
    ("max lead [m]", "max_along_track_lead_m"), ("min h_ref", "min_h_ref"), ("min h_obs", "min_h_obs"),
    ("violation [s]", "time_in_violation_s"), ("infeasible", "infeasible_steps"),
    ("slack at k=0", "applied_slack_steps"),
    ("iterations med/max", "iterations"), ("solve med [ms]", "solve_ms_median"), ("expect", "expect"),
    ("outcome", "outcome"),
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
    rows: list[dict] = []
    unexpected: list[str] = []

    def judged(scenario, result):
        rows.append(summary_row(scenario, result))
        miss = expectation_mismatch(scenario.expect, result.metrics)
        when = f" ({result.outcome.status}, t = {result.outcome.stopped_at:.1f} s)" if result.ok else ""
        verdict = "" if miss is None and result.ok else (
            f"; as expected ({scenario.expect})" if miss is None else f"; NOT AS EXPECTED: {miss}")
        print(f"{scenario.name}: {result.verdict()}{when}{verdict}")
        if miss is not None:
            unexpected.append(f"{scenario.name} ({miss})")

    worst, loaded = load_each([(path, args.overrides, "") for path in args.scenarios])
    worst = max(worst, run_each(loaded, out, judged, what="batch", plots=False if args.no_plots else None,
                                quiet=args.quiet, jobs=args.jobs))
    if unexpected and worst == EXIT_OK:
        worst = EXIT_RUN_FAILED
    _summary(out, rows)
    if rows:
        print(f"{len(rows) - len(unexpected)} of {len(rows)} runs as their scenarios expect"
              + (f"; not as expected: {'; '.join(unexpected)}" if unexpected else ""))
    return worst


def load_each(items) -> tuple[int, list]:
    """items: (path, overrides, sub): each scenario file read with its overrides, to run into out/<name>/<sub>
    (out/<name>/ when sub is empty). Bad input is one line on stderr and the others go on; a folder that two
    items would share is refused naming both files. Returns (EXIT_BAD_INPUT if any was bad else EXIT_OK,
    [(path, scenario, folder)])."""
    from taxitest.results_folder import folder_name
    from taxitest.scenario import load_scenario

    worst, loaded, seen = EXIT_OK, [], {}
    for path, overrides, sub in items:
        try:
            scenario = load_scenario(path, overrides)
            folder = folder_name(scenario.name) + (f"/{sub}" if sub else "")
            if folder in seen:
                raise InputError(f"{path}: key name: {scenario.name!r} is also the name of {seen[folder]}; "
                                 f"expected a name of its own (each run gets out/<name>/)")
            seen[folder] = path
        except InputError as exc:
            print(f"taxitest: error: {exc}", file=sys.stderr)
            worst = EXIT_BAD_INPUT
            continue
        loaded.append((path, scenario, folder))
    return worst, loaded


def run_each(loaded, out: Path, on_result, *, what: str, plots: bool | None, quiet: bool = False,
             jobs: int = 1) -> int:
    """The loop of batch and mismatch: run each loaded (path, scenario, folder) into out/folder in order (or on
    the campaign executor with jobs > 1) and hand each finished run to on_result(scenario, result). A run's
    bad input or fault is one line and the others go on; an interrupted run, or Ctrl-C while one is built or
    plotted, stops the loop after that run (its result still handed over). Returns the exit code of what went
    wrong here (EXIT_BAD_INPUT, EXIT_RUN_FAILED, else EXIT_OK); judging each run is on_result's."""
    worst = EXIT_OK
    total, i = len(loaded), 0
    try:
        for i, (scenario, result) in enumerate(_results(loaded, out, plots=plots, quiet=quiet, jobs=jobs), 1):
            if isinstance(result, (InputError, RunFault)):  # a RunFault: e.g. a plot that cannot be written
                print(f"taxitest: error: {result}", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT if isinstance(result, InputError) else EXIT_RUN_FAILED)
                continue
            on_result(scenario, result)
            if result.outcome.status == "interrupted":
                print(f"taxitest: {what} stopped after run {i}/{total}: {result.outcome.reason}", file=sys.stderr)
                return max(worst, EXIT_RUN_FAILED)
    except KeyboardInterrupt as exc:  # while a run was built or plotted: stop, keep what finished
        done = getattr(exc, "result", None)
        if done is not None:  # interrupted while plotting: the run itself is complete
            on_result(done.parts.scenario, done)
        print(f"taxitest: {what} stopped at run {i + 1}/{total}: {str(exc) or 'interrupted'}", file=sys.stderr)
        worst = max(worst, EXIT_RUN_FAILED)
    return worst


def _summary(out: Path, rows: list[dict]) -> None:
    """summary.csv and summary.md of the runs that ran (nothing when none did)."""
    from taxitest.commands.compare import table
    from taxitest.interrupts import deferred

    if not rows:
        return
    with deferred():  # a second Ctrl-C does not cut the summary short
        with open(out / "summary.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=SUMMARY_KEYS, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        md = table([(r["scenario"], r) for r in rows], markdown=True, columns=TABLE_COLUMNS)
        (out / "summary.md").write_text(md + "\n")
    print(table([(r["scenario"], r) for r in rows], markdown=False, columns=TABLE_COLUMNS))
    print(f"summary: {out / 'summary.csv'}, {out / 'summary.md'}")


def _results(loaded, out: Path, *, plots: bool | None, quiet: bool, jobs: int):
    """(scenario, RunResult or InputError) in the order of the files: here one by one, or on the campaign
    executor with -j N."""
    if jobs < 1:
        raise InputError(f"-j {jobs}: expected at least 1")
    if jobs > 1:
        from taxitest.campaign.parallel import run_scenarios

        yield from run_scenarios(loaded, out, jobs, plots)
        return
    from taxitest.experiment import run_scenario

    for i, (_, scenario, folder) in enumerate(loaded, 1):
        try:
            yield scenario, run_scenario(scenario, out / folder, plots=plots, progress=False if quiet else None,
                                         label=f"run {i}/{len(loaded)} {scenario.name}")
        except (InputError, RunFault) as exc:
            yield scenario, exc


def run_outcome(metrics: dict) -> str:
    """What a run came to, from its metrics: "safe" (reached the goal with both conditions held at every
    plant step), "unsafe" (a condition failed at some plant step, goal or not), "no_goal" (safe, but the
    time ran out first), or "failed" (it stopped with an error, was interrupted, its plant stopped, or it
    logged nothing). "failed" is never what a scenario expects."""
    status = metrics.get("status")
    if status not in ("reached_goal", "timeout") or not metrics.get("control_steps"):
        return "failed"
    if is_safe(metrics):
        return "safe" if status == "reached_goal" and metrics.get("reached_goal") else "no_goal"
    return "unsafe" if _violated(metrics) else "failed"  # not safe, yet no violation measured: a gap in the record


def _violated(metrics: dict) -> bool:
    """A safety condition measurably failed: a barrier below 0, time in violation, or a non-finite barrier value."""
    def number(key):
        v = metrics.get(key)
        return v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None

    h_ref, h_obs, violation, nonfinite = (number(k) for k in ("min_h_ref", "min_h_obs", "time_in_violation_s",
                                                              "nonfinite_barrier_steps"))
    if ((h_ref is not None and h_ref < 0) or (h_obs is not None and h_obs < 0)
            or (violation is not None and violation > 0) or (nonfinite is not None and nonfinite > 0)):
        return True
    # a traffic run: another aircraft's conditions, or a pair closer than its Δ (or not finite: unsafe time)
    if any(_violated(each) for each in metrics.get("traffic", {}).values()):
        return True
    return any((rec.get("margin_m") is not None and rec["margin_m"] < 0) or (rec.get("violation_s") or 0) > 0
               for rec in metrics.get("separation", {}).values())


def expectation_mismatch(expect: str, metrics: dict) -> str | None:
    """None when the run's outcome is the one its scenario expects; else one line saying what happened."""
    got = run_outcome(metrics)
    if got == expect:
        return None
    detail = [f"min h_ref {metrics['min_h_ref']:.3g}" if metrics.get("min_h_ref") is not None else None,
              f"min h_obs {metrics['min_h_obs']:.3g}" if metrics.get("min_h_obs") is not None else None,
              f"{metrics.get('status')}" + (f": {metrics['reason']}" if metrics.get("reason") else "")]
    if "traffic" in metrics:  # what broke besides the ego: another aircraft, a pair
        from taxitest.experiment import traffic_unsafe

        detail += traffic_unsafe(metrics)
    return f"expected {expect}, got {got} ({', '.join(d for d in detail if d)})"


def summary_row(scenario, result) -> dict:
    """One row of the summary: the run's metrics, the settings that tell rows apart, expectation and outcome."""
    m = result.metrics
    c = scenario.controller
    model = _model_of(scenario, result)
    option = lambda name: getattr(c.options, name, None)  # noqa: E731 - the type's option, None if it has none
    row = {k: m.get(k) for k in SUMMARY_KEYS}
    row.update(
        horizon=option("horizon"), solver=option("solver"),
        sqp_iterations=option("sqp_iterations") if option("solver") == "clarabel" else None,
        observer_gain=option("observer_gain"), force_min=model.force_min,
        force_max=model.force_max, expect=scenario.expect, outcome=run_outcome(m),
    )
    row["controller_setting"] = _controller_setting(c)
    row["force_bounds"] = f"[{model.force_min:g}, {model.force_max:g}]"
    median, most = m.get("iterations_median"), m.get("iterations_max")
    row["iterations"] = "-" if median is None else f"{median:g}/{most:g}"
    return row


def _model_of(scenario, result):
    """The run's unicycle model: from its parts, or (a run on the parallel executor comes back without them)
    the aircraft's [model] with the scenario's overrides, as taxitest.scenario.build composes it."""
    parts = getattr(result, "parts", None)
    if parts is not None:
        return parts.aircraft.model
    import dataclasses

    from taxitest.aircraft import load_aircraft

    return dataclasses.replace(load_aircraft(scenario.aircraft).model, **scenario.model)


def _controller_setting(c) -> str:
    solver = getattr(c.options, "solver", None)
    if solver is None:
        return c.kind
    if solver == "ipopt":
        return f"{c.kind} IPOPT"
    rounds = c.options.sqp_iterations
    return f"{c.kind} 1 lin." if rounds == 1 else f"{c.kind} SQP ≤{rounds}"
