"""One scenario run end to end: build the parts, run the loop, write the results folder.

results/<run>/ holds scenario.toml (resolved, every default filled in; it runs again as it is),
log.csv (one row per control step) with columns.csv beside it (each column's unit and meaning),
metrics.json, and the plots. scenario.toml's [provenance] and metrics.json's "provenance" say what
else produced them (taxitest.provenance: versions, commit, the airport and aircraft files read).
A run that stops early keeps what it logged and says where it stopped.

The verdict comes from this run alone: the run holds an exclusive lock on its folder while it writes
there (taxitest.results_folder: a second run into it is refused), removes whatever an earlier run left,
and computes its metrics from the rows its own recorder wrote (kept in memory as written), never by
reading back a file. metrics.json and error.txt are written atomically, with Ctrl-C and SIGTERM held
back until they are, so a run with a log always has its metrics.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from taxitest.errors import RunFault
from taxitest.interrupts import deferred
from taxitest.log_columns import columns_text
from taxitest.metrics import compute_metrics, is_safe
from taxitest.progress import ProgressBar
from taxitest.provenance import json_ready, run_provenance, without_none
from taxitest.recorder import CsvRecorder
from taxitest.results_folder import ResultsFolder, write_file
from taxitest.runner import Loop, Outcome
from taxitest.scenario.build import RunParts, build_controller, build_parts, build_plant, build_sensing
from taxitest.scenario.schema import Scenario
from taxitest.scenario.toml_writer import dumps


@dataclass
class RunResult:
    out_dir: Path
    outcome: Outcome
    metrics: dict
    parts: RunParts
    log: dict = field(default_factory=dict, repr=False)  # log.csv's columns as written (for plots after the run)

    @property
    def ok(self) -> bool:
        """Reached the goal with both safety conditions held at every plant step."""
        return bool(self.metrics["reached_goal"]) and is_safe(self.metrics)

    def verdict(self) -> str:
        """One line: "ok", or "FAILED: " and why (how the run ended, and what was unsafe)."""
        if self.ok:
            return "ok"
        m, o = self.metrics, self.outcome
        why = []
        if not m["reached_goal"]:
            reason = " ".join(o.reason.split())
            why.append(f"{o.status} at t = {o.stopped_at:.1f} s" + (f" ({reason})" if reason else ""))
        if not is_safe(m):
            why.append("unsafe: " + unsafe_text(m))
        return "FAILED: " + "; ".join(why)


def unsafe_text(m: dict) -> str:
    """What broke the safety conditions, from a run's metrics."""
    parts = []
    if m.get("min_h_ref") is None:
        parts.append("no h_ref was logged")
    elif m["min_h_ref"] < 0:
        parts.append(f"min h_ref {m['min_h_ref']:.3g} < 0")
    if m.get("obstacles") and (m.get("min_h_obs") is None or m["min_h_obs"] < 0):
        parts.append("no h_obs was logged" if m.get("min_h_obs") is None else f"min h_obs {m['min_h_obs']:.3g} < 0")
    if m.get("nonfinite_barrier_steps"):
        parts.append(f"{m['nonfinite_barrier_steps']} control steps with a barrier value that is not finite")
    if m.get("time_in_violation_s"):
        parts.append(f"{m['time_in_violation_s']:.2f} s in violation")
    if m.get("status") == "non_finite":
        parts.append("a value was not finite")
    if m.get("status") == "io_error":
        parts.append("the record is incomplete")
    parts += traffic_unsafe(m)
    return ", ".join(parts) or "not shown safe"


def traffic_unsafe(m: dict) -> list[str]:
    """What broke in a traffic run besides the ego: another aircraft's conditions, a pair's separation."""
    parts = [f"{name}: {unsafe_text(each)}" for name, each in m.get("traffic", {}).items() if not is_safe(each)]
    for pair, rec in m.get("separation", {}).items():
        if rec["margin_m"] is None:
            parts.append(f"separation {pair} not shown (a distance was not finite or never evaluated)")
        elif rec["margin_m"] < 0 or rec["violation_s"] > 0:
            parts.append(f"separation {pair} {rec['min_distance_m']:.2f} m < Δ {rec['safe_distance_m']:.2f} m "
                         f"({rec['violation_s']:.2f} s)")
    return parts


def check_scenario(scenario: Scenario) -> str:
    """Build every part of a run (airport, route, reference, obstacles, plant, controller) without
    running it or writing anything; a one-line summary. Bad input raises InputError as a run would."""
    parts = build_parts(scenario)
    if scenario.traffic is not None:
        from taxitest.traffic.experiment import check_traffic

        traffic = check_traffic(scenario, parts)
        return (f"{scenario.name}: ok: {parts.reference.length:.0f} m for the ego, obstacles: {len(parts.obstacles)}, "
                f"{scenario.controller.kind} on {scenario.plant.kind}; {traffic}")
    plant, _ = build_sensing(parts, build_plant(parts))
    try:
        controller = build_controller(parts)
    finally:
        plant.close()
    steps = math.ceil(parts.duration / controller.dt)
    route = f"{len(parts.route.names)} nodes, " if parts.route is not None else "a straight line, "
    return (f"{scenario.name}: ok: {route}{parts.reference.length:.0f} m, reference {parts.reference.duration:.1f} s, "
            f"run at most {parts.duration:.1f} s ({steps} control steps), obstacles: {len(parts.obstacles)}, "
            f"{scenario.controller.kind} on {scenario.plant.kind}")


def run_scenario(scenario: Scenario, out_dir: Path, *, sinks=(), pacer=None, progress: bool | None = None,
                 plots: bool | None = None, label: str | None = None, telemetry=None) -> RunResult:
    """Run a scenario into out_dir. label: what the progress bar says (e.g. "run 3/11 name"). A scenario with
    traffic runs in taxitest.traffic.experiment, streaming to telemetry (a TrafficTelemetry) if given."""
    from taxitest.traffic.files import clear_traffic

    parts = build_parts(scenario)
    with ResultsFolder(out_dir) as folder:
        folder.clear()
        if scenario.traffic is not None:
            from taxitest.traffic.experiment import run_traffic

            return run_traffic(scenario, parts, folder, telemetry=telemetry, pacer=pacer, progress=progress,
                               plots=plots, label=label)
        clear_traffic(folder)
        out = folder.path
        plant, measure = build_sensing(parts, build_plant(parts))
        try:
            controller = build_controller(parts)
            provenance = run_provenance(parts)
            _write(out / "scenario.toml", dumps({**scenario.resolved, "provenance": without_none(provenance)}),
                   "the run did not start")
        except BaseException:
            plant.close()
            raise
        recorder = CsvRecorder(out / "log.csv")
        wanted = ProgressBar.wanted() if progress is None else progress
        bar = ProgressBar(parts.reference.length, label or scenario.name) if wanted else None
        loop = Loop(
            plant=plant, controller=controller, monitor=parts.monitor, start=parts.start, duration=parts.duration,
            goal=parts.goal, goal_tolerance=scenario.goal_tolerance, info=parts.info, sinks=sinks, on_step=recorder,
            pacer=pacer, progress=bar, earliest_goal_time=0.5 * parts.reference.duration, measure=measure,
        )
        try:
            outcome = loop.run()
        except KeyboardInterrupt as exc:  # arrived while the loop was closing its sinks
            outcome = Outcome("interrupted", loop._t, str(exc) or "interrupted by the user")
        with deferred():
            outcome = finish_run(outcome, [recorder], [plant], bar)
            metrics = _metrics(scenario, parts, recorder, outcome, controller.dt)
            metrics["provenance"] = json_ready(provenance)
            what = f"the run ended as {outcome.status}"
            folder.release_reserve()  # room for the verdict when the log has filled the disk
            _write(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False) + "\n", what)
            if outcome.traceback:
                _write(out / "error.txt", outcome.traceback, what)
            if recorder.rows_written:
                _write(out / "columns.csv", columns_text(list(recorder.columns()), parts.aircraft.input_units), what)
        result = RunResult(out, outcome, metrics, parts, recorder.columns() if recorder.rows_written else {})
        plotted = outcome.status not in ("interrupted", "io_error")  # an io_error: the disk is full
        if (scenario.plots if plots is None else plots) and recorder.rows_written and plotted:
            try:
                _plot(out, recorder.columns(), parts, scenario, metrics)
            except KeyboardInterrupt as exc:
                exc.result = result  # the run is complete: a batch keeps its row
                raise
    return result


def finish_run(outcome: Outcome, writers, plants, bar) -> Outcome:
    """Close every log, then (whatever happens) every plant and the bar; a log that cannot be completed makes
    the run an io_error. Shared by the traffic run (taxitest.traffic.experiment)."""
    try:
        for writer in writers:
            try:
                writer.close()
            except OSError as exc:
                if outcome.status != "io_error":
                    outcome = Outcome("io_error", outcome.stopped_at, f"{exc.filename}: {exc.strerror}",
                                      wall_s=outcome.wall_s)
    finally:
        for plant in plants:
            plant.close()
        if bar is not None:
            bar.finish(outcome.status == "reached_goal")
    return outcome


def _metrics(scenario: Scenario, parts: RunParts, recorder: CsvRecorder, outcome: Outcome, dt: float) -> dict:
    metrics = compute_metrics(recorder.columns(), asdict(outcome), dt, obstacles=len(parts.obstacles))
    metrics["scenario"] = scenario.name
    metrics["plant"] = scenario.plant.kind
    metrics["controller"] = scenario.controller.kind
    metrics["aircraft"] = scenario.aircraft
    if parts.route is not None:
        metrics["route_nodes"] = list(parts.route.names)
    metrics["route_length_m"] = parts.reference.length
    metrics["reference_duration_s"] = parts.reference.duration
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in metrics.items()}


def _plot(out: Path, log: dict, parts: RunParts, scenario: Scenario, metrics: dict):
    from taxitest.plotting.run_plots import plot_run

    kept = f"{out}/log.csv and metrics.json are complete (status {metrics['status']}, safe: {metrics['safe']})"
    try:
        plot_run(out, log, parts.reference, parts.obstacles, scenario.controller.w, parts.airport,
                 title=f"{scenario.controller.kind} on {scenario.plant.kind}", model=parts.aircraft.model,
                 units=parts.aircraft.input_units)
    except KeyboardInterrupt as exc:
        raise type(exc)(f"{str(exc) or 'interrupted'} while plotting; {kept}") from None
    except OSError as exc:
        raise RunFault(f"{exc.filename or out}: cannot write a plot: {exc.strerror}; {kept}") from None


def _write(path: Path, text: str, context: str):
    try:
        write_file(path, text)
    except OSError as exc:
        raise RunFault(f"{exc.filename}: cannot write: {exc.strerror}; {context}") from None
