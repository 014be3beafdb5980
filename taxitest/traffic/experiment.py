"""A traffic scenario run end to end (taxitest.experiment.run_scenario hands scenarios with traffic here).

The results folder holds what a one-aircraft run writes for the ego (scenario.toml, log.csv, columns.csv,
metrics.json, its plots) and: traffic/<name>.csv for every other aircraft and ground vehicle (the same columns as
log.csv), separation.csv (each pair's least distance per window, taxitest.traffic.results),
traffic_map.png and separation.png. metrics.json has the ego's metrics at the top level, where status,
reached_goal and safe speak for the whole run (every aircraft reached its goal; every aircraft kept its
conditions and every pair its separation), and under `traffic` each other aircraft's own metrics, computed
like the ego's from its own recorder's rows; `min_separation_m` and `separation` from separation.csv;
`resolution` (the holds planned, the conflicts left to the barriers) and `deadlock`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import asdict
from pathlib import Path

from taxitest.errors import RunFault
from taxitest.experiment import finish_run
from taxitest.interrupts import deferred
from taxitest.metrics import compute_metrics, is_safe
from taxitest.progress import ProgressBar
from taxitest.recorder import CsvRecorder
from taxitest.runner import Outcome, Stack
from taxitest.scenario.build import build_controller, build_parts, build_plant, build_sensing
from taxitest.scenario.toml_writer import dumps
from taxitest.traffic.build import TrafficParts, build_traffic
from taxitest.traffic.deadlock import DeadlockDetector
from taxitest.traffic.files import clear_traffic
from taxitest.traffic.loop import AircraftRun, TrafficLoop, VehicleRun
from taxitest.traffic.results import SeparationWriter, read_separation, separation_metrics
from taxitest.traffic.schema import EGO
from taxitest.traffic.separation import SeparationMonitor
from taxitest.traffic.sizes import pair_key


def build_all(scenario, ego_parts) -> tuple[TrafficParts, list]:
    """The traffic parts and, per aircraft, (member, parts with the others as its controller's obstacles,
    plant, measure, controller). On an error every plant made so far is closed."""
    tp = build_traffic(scenario, scenario.traffic, ego_parts, build_parts)
    built = []
    try:
        for m in tp.members:
            parts = dataclasses.replace(m.parts, obstacles=list(m.parts.obstacles) + m.obstacles)
            plant, measure = build_sensing(parts, build_plant(parts))
            built.append([m, parts, plant, measure, None])
            built[-1][4] = build_controller(parts)
    except BaseException:
        for entry in built:
            entry[2].close()
        raise
    return tp, built


def check_traffic(scenario, ego_parts) -> str:
    """The traffic part of `taxitest run --check`: build every aircraft and plan the holds, run nothing."""
    tp, built = build_all(scenario, ego_parts)
    for entry in built:
        entry[2].close()
    holds, unresolved = tp.resolution.holds, tp.resolution.unresolved
    return (f"traffic: {len(tp.members) - 1} other aircraft, {len(tp.vehicles)} vehicles; "
            f"{len(holds)} holds planned, {len(unresolved)} conflicts left to the barriers; "
            f"run at most {tp.duration:.1f} s")


def run_traffic(scenario, ego_parts, folder, *, telemetry=None, pacer=None, progress: bool | None = None,
                plots: bool | None = None, label: str | None = None):
    """Run a traffic scenario into a claimed results folder; a taxitest.experiment.RunResult."""
    from taxitest.experiment import RunResult, _write
    from taxitest.provenance import json_ready, run_provenance, without_none

    out = folder.path
    clear_traffic(folder)
    traffic_dir = out / "traffic"
    tp, built = build_all(scenario, ego_parts)
    try:
        scenario.resolved["duration"] = tp.duration
        provenance = run_provenance(ego_parts, {m.name: parts for m, parts, *_ in built if m.name != EGO})
        _write(out / "scenario.toml", dumps({**scenario.resolved, "provenance": without_none(provenance)}),
               "the run did not start")
        traffic_dir.mkdir(exist_ok=True)
    except BaseException:
        for entry in built:
            entry[2].close()
        raise
    wanted = ProgressBar.wanted() if progress is None else progress
    bar = ProgressBar(ego_parts.reference.length, label or scenario.name) if wanted else None
    runs, recorders = [], {}
    for m, parts, plant, measure, controller in built:
        recorder = CsvRecorder(out / "log.csv" if m.name == EGO else traffic_dir / f"{m.name}.csv")
        recorders[m.name] = recorder
        ego = m.name == EGO
        sinks = [telemetry.channel(m.name)] if telemetry is not None else []
        steps = max(0, int(math.ceil((tp.duration - m.start_time) / plant.dt - 1e-9)))  # 0: timeout at once
        stack = Stack(
            plant=plant, controller=controller, monitor=parts.monitor, start=parts.start, goal=parts.goal,
            goal_tolerance=scenario.goal_tolerance, n_steps=steps,
            info=parts.info, start_time=m.start_time, earliest_goal_time=0.5 * m.reference.duration, measure=measure,
            on_step=recorder, sinks=sinks, progress=bar if ego else None, pacer=pacer if ego else None,
            duration=tp.duration,
        )
        runs.append(AircraftRun(m.name, stack, m.start_time, m.cooperative, m.reference))
    vehicles = []
    for name, vehicle in tp.vehicles.items():
        recorder = CsvRecorder(traffic_dir / f"{name}.csv")
        recorders[name] = recorder
        on_step = recorder
        if telemetry is not None:
            on_step = _observed(recorder, telemetry, name)
        vehicles.append(VehicleRun(name, vehicle, name in tp.cooperative_vehicles, on_step))
    separation = SeparationMonitor([m.name for m in tp.members], tp.vehicles, tp.safe)
    try:
        writer = SeparationWriter(out / "separation.csv", list(separation.pairs))
    except OSError as exc:  # a full disk before the run: a fault naming the file, every plant closed
        for entry in built:
            entry[2].close()
        raise RunFault(f"{exc.filename or out / 'separation.csv'}: cannot write: {exc.strerror}; "
                       "the run did not start") from None
    loop = TrafficLoop(runs, vehicles, tp.feeds, separation,
                       DeadlockDetector(tp.safe, hold_s=scenario.traffic.coordination.deadlock_s), tp.duration,
                       on_separation=writer.write)
    try:
        result = loop.run()
    except KeyboardInterrupt as exc:  # arrived while the loop was closing its sinks
        result = None
        interrupted = Outcome("interrupted", loop._t, str(exc) or "interrupted by the user")
    finally:
        if telemetry is not None:
            telemetry.close()
    with deferred():
        outcome = result.outcome if result is not None else interrupted
        outcome = finish_run(outcome, list(recorders.values()) + [writer], [e[2] for e in built], bar)
        each = result.aircraft if result is not None else {m.name: outcome for m in tp.members}
        metrics = _metrics(scenario, tp, built, recorders, each, outcome, out / "separation.csv",
                           result.deadlock if result is not None else None)
        metrics["provenance"] = json_ready(provenance)
        what = f"the run ended as {outcome.status}"
        folder.release_reserve()  # room for the verdict when the logs have filled the disk
        _write(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False) + "\n", what)
        if outcome.traceback:
            _write(out / "error.txt", outcome.traceback, what)
        if recorders[EGO].rows_written:
            from taxitest.log_columns import columns_text

            _write(out / "columns.csv", columns_text(list(recorders[EGO].columns()), ego_parts.aircraft.input_units),
                   what)
    if (scenario.plots if plots is None else plots) and recorders[EGO].rows_written and outcome.status != "interrupted":
        _plot(out, scenario, tp, built, recorders, metrics)
    return RunResult(out, outcome, metrics, ego_parts)


def _observed(recorder, telemetry, name: str):
    def on_step(record, stats):
        recorder(record, stats)
        telemetry.observe(name, record.t, record.x)

    return on_step


def _clean(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _aircraft_metrics(member, parts, controller, recorder, outcome: Outcome) -> dict:
    m = compute_metrics(recorder.columns(), asdict(outcome), controller.dt, obstacles=len(parts.monitor.obstacles))
    s = parts.scenario
    m.update({"aircraft": s.aircraft, "plant": s.plant.kind, "controller": s.controller.kind,
              "start_time_s": member.start_time, "cooperative": member.cooperative,
              "route_length_m": member.reference.length, "reference_duration_s": member.reference.duration})
    if parts.route is not None:
        m["route_nodes"] = list(parts.route.names)
    return _clean(m)


def _metrics(scenario, tp: TrafficParts, built, recorders, each: dict, outcome: Outcome, separation_csv: Path,
             deadlock) -> dict:
    per = {}
    for member, parts, _, _, controller in built:
        per[member.name] = _aircraft_metrics(member, parts, controller, recorders[member.name], each[member.name])
    ego = per.pop(EGO)
    safe = {pair_key(a, b): d for (a, b), d in tp.safe.items()}
    try:
        columns = read_separation(separation_csv) if separation_csv.exists() else {}
    except OSError:
        columns = {}
    sep = separation_metrics(columns, safe)
    metrics = dict(ego)
    metrics.update({
        "scenario": scenario.name,
        "status": outcome.status,
        "reason": outcome.reason,
        "reached_goal": outcome.status == "reached_goal",
        "time_to_goal_s": ego.get("time_to_goal_s"),
        "stopped_at_s": outcome.stopped_at,
        "wall_s": outcome.wall_s,
        "real_time_factor": outcome.stopped_at / outcome.wall_s if outcome.wall_s > 0 else None,
        "ego": {k: ego[k] for k in ("status", "reason", "reached_goal", "time_to_goal_s", "stopped_at_s", "safe")},
        "traffic": per,
        "vehicles": {name: {"start_time_s": v.spec.start_time, "speed_m_s": v.spec.speed,
                            "path_length_m": v.path.length, "radius_m": v.radius}
                     for name, v in tp.vehicles.items()},
        **sep,
        "resolution": {
            "enabled": scenario.traffic.coordination.resolution,
            "holds": [h.as_dict() for h in tp.resolution.holds],
            "unresolved": [dataclasses.asdict(c) for c in tp.resolution.unresolved],
        },
        "deadlock": None if deadlock is None else {"since_s": deadlock.since, "members": list(deadlock.members),
                                                   "reason": deadlock.reason},
    })
    metrics["robustness_m"] = _robustness(ego, per, sep)
    metrics["safe"] = is_safe(metrics)
    return _clean(metrics)


def _robustness(ego: dict, per: dict, sep: dict) -> float | None:
    """The run's least safety margin [m]: every aircraft's (corridor and static obstacles) and every pair's
    (distance − Δ); −inf when a separation was not finite, None when an aircraft's is unknown."""
    values = [ego.get("robustness_m")] + [a.get("robustness_m") for a in per.values()]
    margin = sep["min_separation_margin_m"]
    values.append(-math.inf if margin is None else margin)
    return None if any(v is None for v in values) else float(min(values))


def _plot(out: Path, scenario, tp: TrafficParts, built, recorders, metrics: dict) -> None:
    from taxitest.experiment import _plot as plot_ego
    from taxitest.traffic.plots import plot_separation, plot_traffic_map

    ego_parts = next(e[1] for e in built if e[0].name == EGO)
    plot_ego(out, recorders[EGO].columns(), dataclasses.replace(ego_parts, obstacles=ego_parts.monitor.obstacles),
             scenario, metrics)
    logs = {name: r.columns() for name, r in recorders.items() if r.rows_written}
    references = {m.name: m.reference for m in tp.members}
    radii = {m.name: m.radius for m in tp.members} | {n: v.radius for n, v in tp.vehicles.items()}
    closest = None
    pairs = metrics.get("separation", {})
    if pairs:
        key, rec = min(pairs.items(), key=lambda kv: kv[1]["margin_m"] if kv[1]["margin_m"] is not None else -1e9)
        t_min = _closest_time(logs, *key.split("~"))
        if t_min is not None:
            closest = (*key.split("~"), t_min)
    merged: dict[tuple, dict] = {}  # a hold lengthened by a later decision is drawn once, with its whole time
    for h in metrics["resolution"]["holds"]:
        key = (h["aircraft"], h["s_m"])
        if key in merged:
            merged[key]["duration_s"] += h["duration_s"]
        else:
            xy = [float(v) for v in tp.member(h["aircraft"]).track.at_length(h["s_m"])[0]]
            merged[key] = dict(h, xy=xy)
    holds = list(merged.values())
    try:
        plot_traffic_map(out / "traffic_map.png", logs, references, ego_parts.airport, radii=radii,
                         holds=holds, closest=closest, title=f"{scenario.name}: traffic")
        plot_separation(out / "separation.png", read_separation(out / "separation.csv"),
                        {k: v["safe_distance_m"] for k, v in pairs.items()}, title=f"{scenario.name}: separation")
    except OSError as exc:
        raise RunFault(f"{exc.filename or out}: cannot write a plot: {exc.strerror}") from None


def _closest_time(logs: dict, a: str, b: str) -> float | None:
    """When the logged positions of a and b came closest (the plot's marker; the metric is on plant states)."""
    import numpy as np

    la, lb = logs.get(a), logs.get(b)
    if not la or not lb or not la.get("t") or not lb.get("t"):
        return None
    t = np.union1d(la["t"], lb["t"])
    pa = np.column_stack([np.interp(t, la["t"], la["x"]), np.interp(t, la["t"], la["y"])])
    pb = np.column_stack([np.interp(t, lb["t"], lb["x"]), np.interp(t, lb["t"], lb["y"])])
    d = np.hypot(*(pa - pb).T)
    return float(t[int(np.nanargmin(d))]) if np.any(np.isfinite(d)) else None
