"""Metrics of a run, computed from its record (log.csv columns) and its outcome, apart from the run."""

from __future__ import annotations

import math

import numpy as np


def compute_metrics(log: dict[str, list], outcome: dict, dt_control: float) -> dict:
    """log: columns of log.csv; outcome: {status, stopped_at, reason, time_to_goal, wall_s}."""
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
    metrics = {
        "status": outcome.get("status"),
        "reason": outcome.get("reason", ""),
        "reached_goal": outcome.get("status") == "reached_goal",
        "time_to_goal_s": outcome.get("time_to_goal"),
        "stopped_at_s": simulated,
        "control_steps": n,
        "rms_cross_track_m": _rms(cross),
        "max_cross_track_m": _max(np.abs(cross)),
        "rms_tracking_error_m": _rms(err),
        "max_tracking_error_m": _max(err),
        "min_h_ref": _min(h_ref),
        "min_h_obs": _min(h_obs),
        "time_in_violation_s": float(np.nansum(col("violation_s"))) if n else 0.0,
        "solve_ms_median": _pct(solve, 50),
        "solve_ms_p95": _pct(solve, 95),
        "solve_ms_max": _max(solve),
        "infeasible_steps": int(np.sum(feasible == 0)),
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
    return metrics


def is_safe(metrics: dict) -> bool:
    """Both safety conditions held at every plant step."""
    h_ref, h_obs = metrics.get("min_h_ref"), metrics.get("min_h_obs")
    return (h_ref is None or h_ref >= 0) and (h_obs is None or h_obs >= 0)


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


def _mean(a):
    a = _clean(a)
    return float(np.mean(a)) if a.size else None


def _pct(a, q):
    a = _clean(a)
    return float(np.percentile(a, q)) if a.size else None
