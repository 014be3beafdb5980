"""One scenario run end to end: build the parts, run the loop, write the results folder.

results/<run>/ holds scenario.toml (resolved, every default filled in; it runs again as it is),
log.csv (one row per control step), metrics.json, and the plots. A run that stops early keeps
what it logged and says where it stopped.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from taxitest.metrics import compute_metrics, is_safe
from taxitest.progress import ProgressBar
from taxitest.recorder import CsvRecorder, read_log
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

    @property
    def ok(self) -> bool:
        """Reached the goal with both safety conditions held at every plant step."""
        return bool(self.metrics["reached_goal"]) and is_safe(self.metrics)


def run_scenario(scenario: Scenario, out_dir: Path, *, sinks=(), pacer=None, progress: bool | None = None,
                 plots: bool | None = None) -> RunResult:
    parts = build_parts(scenario)
    plant, measure = build_sensing(parts, build_plant(parts))
    controller = build_controller(parts)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.toml").write_text(dumps(scenario.resolved))
    recorder = CsvRecorder(out_dir / "log.csv")
    show_bar = ProgressBar.wanted() if progress is None else progress
    bar = ProgressBar(parts.duration, scenario.name) if show_bar else None
    loop = Loop(
        plant=plant, controller=controller, monitor=parts.monitor, start=parts.start, duration=parts.duration,
        goal=parts.goal, goal_tolerance=scenario.goal_tolerance, info=parts.info, sinks=sinks, on_step=recorder,
        pacer=pacer, progress=bar, earliest_goal_time=0.5 * parts.reference.duration, measure=measure,
    )
    try:
        outcome = loop.run()
    finally:
        recorder.close()
        if bar is not None:
            bar.close()
        close = getattr(plant, "close", None)
        if close is not None:
            close()
    log = read_log(out_dir / "log.csv") if recorder.rows else {}
    metrics = compute_metrics(log, asdict(outcome), controller.dt)
    metrics["scenario"] = scenario.name
    metrics["plant"] = scenario.plant.kind
    metrics["controller"] = scenario.controller.kind
    metrics["aircraft"] = scenario.aircraft
    if parts.route is not None:
        metrics["route_nodes"] = list(parts.route.names)
    metrics["route_length_m"] = parts.reference.length
    metrics["reference_duration_s"] = parts.reference.duration
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float) + "\n")
    if outcome.traceback:
        (out_dir / "error.txt").write_text(outcome.traceback)
    if (scenario.plots if plots is None else plots) and log:
        from taxitest.plotting.run_plots import plot_run

        plot_run(out_dir, log, parts.reference, parts.obstacles, scenario.controller.w, parts.airport,
                 title=f"{scenario.controller.kind} on {scenario.plant.kind}")
    return RunResult(out_dir, outcome, metrics, parts)
