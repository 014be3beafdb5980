"""Metrics of a run, computed from its record (log.csv columns) and its outcome, apart from the run.

The verdict is strict: a run is safe only when every logged control step carries a finite h_ref (and,
when the scenario has obstacles, a finite h_obs), every one of them is ≥ 0, no plant step was in
violation, and the run did not stop on a value that is not finite or with its record cut short by an
OS error (io_error: the steps after the last written row are not in the record). A missing or NaN barrier value is
unsafe, never skipped. "No obstacles" comes from the scenario (the `obstacles` count), never from an
empty column: `min_h_obs` is None only when there were none.
"""

from __future__ import annotations

import math

import numpy as np


def compute_metrics(log: dict[str, list], outcome: dict, dt_control: float, *, obstacles: int) -> dict:
    """log: columns of log.csv; outcome: {status, stopped_at, reason, time_to_goal, wall_s};
    obstacles: how many obstacles the scenario has (the safety monitor's)."""
    n = len(log.get("t", []))

    def col(name):
        return np.asarray(log.get(name, [math.nan] * n), dtype=float)

    cross = col("cross_track")
    err = col("tracking_error")
    h_ref = col("h_ref_min_hold")
    h_obs = col("h_obs_min_hold")
    solve = col("solve_ms")
    feasible = col("feasible")
    active = log.get("active", [""] * n)
    u_f, u_tau = col("u_F"), col("u_tau")
    simulated = float(outcome.get("stopped_at", 0.0))
    wall = float(outcome.get("wall_s", 0.0))
    missing = ~np.isfinite(h_ref)
    if obstacles:
        missing |= ~np.isfinite(h_obs)
    metrics = {
        "status": outcome.get("status"),
        "reason": outcome.get("reason", ""),
        "reached_goal": outcome.get("status") == "reached_goal",
        "safe": False,  # set below, from the values above it
        "time_to_goal_s": outcome.get("time_to_goal"),
        "stopped_at_s": simulated,
        "control_steps": n,
        "obstacles": int(obstacles),
        "rms_cross_track_m": _rms(cross),
        "max_cross_track_m": _max(np.abs(cross)),
        "rms_tracking_error_m": _rms(err),
        "max_tracking_error_m": _max(err),
        "min_h_ref": _min(h_ref),
        "min_h_obs": _min(h_obs) if obstacles else None,
        "nonfinite_barrier_steps": int(np.count_nonzero(missing)),
        "time_in_violation_s": float(np.nansum(col("violation_s"))) if n else 0.0,
        "robustness_m": _least(col("robustness_min_hold")) if "robustness_min_hold" in log else None,
        "solve_ms_median": _pct(solve, 50),
        "solve_ms_p95": _pct(solve, 95),
        "solve_ms_max": _max(solve),
        "infeasible_steps": int(np.sum(feasible == 0)),
        "applied_slack_steps": int(np.sum(col("slack_applied") > 0.0)),  # the command sent needed slack
        "max_along_track_lead_m": _max(_along_track(col) + 0.0),  # + 0.0: no −0 when it never leads
        "iterations_median": _pct(col("iterations"), 50),
        "iterations_max": _max(col("iterations")),
        "cbf_active_steps": int(sum(1 for a in active if isinstance(a, str) and a.strip())),
        "control_effort_force": float(np.nansum(u_f**2) * dt_control) if n else 0.0,
        "control_effort_torque": float(np.nansum(u_tau**2) * dt_control) if n else 0.0,
        "wall_s": wall,
        "real_time_factor": simulated / wall if wall > 0 else None,
    }
    for raw in ("raw_throttle", "raw_brake_left", "raw_brake_right", "raw_steer_cmd"):
        if raw in log:
            values = col(raw)
            metrics[f"{raw[4:]}_mean"] = _mean(np.abs(values))
            metrics[f"{raw[4:]}_max"] = _max(np.abs(values))
    metrics["safe"] = is_safe(metrics)
    return metrics


def _along_track(col) -> np.ndarray:
    """(p − p_ref(t))·T(θ_ref) per control step [m]: positive when the aircraft is ahead of its reference point."""
    theta = col("theta_ref")
    return (col("x") - col("x_ref")) * np.cos(theta) + (col("y") - col("y_ref")) * np.sin(theta)


def is_safe(metrics: dict) -> bool:
    """Both safety conditions held at every plant step, and every value that says so is there and finite.

    Anything missing (no h_ref, an unknown obstacle count, a NaN barrier value, a record cut short by an
    OS error) is not safe. A traffic run's metrics (taxitest.traffic.experiment) are safe only when every
    other aircraft's are and every pair kept its separation (separation_safe)."""
    h_ref, h_obs, obstacles = metrics.get("min_h_ref"), metrics.get("min_h_obs"), metrics.get("obstacles")
    if not _number(h_ref) or not h_ref >= 0:
        return False
    if not isinstance(obstacles, int) or isinstance(obstacles, bool) or obstacles < 0:
        return False
    if obstacles and (not _number(h_obs) or not h_obs >= 0):
        return False
    if metrics.get("nonfinite_barrier_steps") != 0 or metrics.get("status") in ("non_finite", "io_error"):
        return False
    violation = metrics.get("time_in_violation_s")
    if not (_number(violation) and violation == 0):
        return False
    if "traffic" in metrics or "separation" in metrics:  # a traffic run: every aircraft and every pair too
        if metrics.get("separation_safe") is not True:
            return False
        return all(is_safe(each) for each in metrics.get("traffic", {}).values())
    return True


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _clean(a):
    a = np.asarray(a, dtype=float)
    return a[np.isfinite(a)]


def _rms(a):
    a = _clean(a)
    return float(np.sqrt(np.mean(a**2))) if a.size else None


def _max(a):
    a = _clean(a)
    return float(np.max(a)) if a.size else None


def _min(a):
    a = _clean(a)
    return float(np.min(a)) if a.size else None


def _least(a):
    """The least value, where a value that is not a number (a missing or corrupt cell) counts as −inf."""
    a = np.asarray(a, dtype=float)
    return float(np.min(np.where(np.isnan(a), -np.inf, a))) if a.size else None


def _mean(a):
    a = _clean(a)
    return float(np.mean(a)) if a.size else None


def _pct(a, q):
    a = _clean(a)
    return float(np.percentile(a, q)) if a.size else None
