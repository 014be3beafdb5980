"""Plots of one run and of several runs together, drawn from log.csv columns.

Each figure shows what the verdict judges, in metres and in the model's own units:
- the corridor: the distance ‖p − p_ref(t)‖ to the time-stamped reference point against w (what
  h_ref = ½(w² − ‖p − p_ref(t)‖²) measures, along-track lag included), its worst value over each
  control hold recovered exactly from h_ref_min_hold, and the cross-track distance to the path on
  its own panel (a run can be on the line and still outside the corridor, far behind p_ref(t));
- clearances: w − ‖p − p_ref(t)‖ and ‖p − p_o(t)‖ − Δ_o per obstacle [m], negative is a violation;
- inputs: u_F and u_τ in the units of the aircraft descriptor's model (N and N m for the paper's
  unicycle, m/s² and rad/s² for aircraft calibrated per unit mass) with their bounds, and the speed
  along the nose with v_ref (negative while a tug pushes the aircraft back).
A pushback and the hold after it are shaded on every time axis.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

COLORS = ("tab:blue", "black", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive")
PHASE_SHADES = {"pushback": ("tab:olive", "pushback (tug)"), "hold": ("tab:gray", "hold (tug gone)")}


def plot_run(out_dir: Path, log: dict, reference, obstacles, w: float, airport=None, title: str = "", *,
             model=None, units: tuple[str, str] = ("N", "N m")) -> list[Path]:
    """trajectory.png, barriers.png and inputs.png in out_dir; returns their paths.

    model: the controller's ModelParams (its input bounds are drawn); units: (u_F, u_τ) units."""
    out_dir = Path(out_dir)
    runs = [(title or "run", log)]
    return [
        _save(trajectory_figure(runs, reference, obstacles, w, airport), out_dir / "trajectory.png"),
        _save(clearance_figure(runs, obstacles, w), out_dir / "barriers.png"),
        _save(inputs_figure(log, reference, title, model=model, units=units), out_dir / "inputs.png"),
    ]


def plot_comparison(path: Path, runs: Sequence[tuple[str, dict]], reference, obstacles, w: float, airport=None) -> Path:
    """One figure overlaying runs: map, distance to p_ref(t) against w, and the clearances [m]."""
    fig = plt.figure(figsize=(13, 10))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.4, 1, 1])
    ax_map = fig.add_subplot(grid[0, 0])
    ax_dist = fig.add_subplot(grid[0, 1])
    ax_cross = fig.add_subplot(grid[1, 1], sharex=ax_dist)
    ax_ref = fig.add_subplot(grid[1, 0])
    ax_obs = fig.add_subplot(grid[2, 0], sharex=ax_ref)
    ax_note = fig.add_subplot(grid[2, 1])
    _draw_map(ax_map, runs, reference, obstacles, w, airport)
    _draw_distance(ax_dist, runs, w)
    _draw_cross_track(ax_cross, runs, w)
    _draw_corridor_margin(ax_ref, runs, w)
    _draw_obstacle_clearance(ax_obs, runs, obstacles)
    _draw_verdict_note(ax_note, runs, w, obstacles)
    return _save(fig, Path(path))


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# -- quantities from the log ------------------------------------------------------------------------
def _column(log: dict, name: str) -> np.ndarray:
    return np.asarray(log.get(name, [np.nan] * len(log.get("t", []))), dtype=float)


def worst_distance(log: dict, w: float) -> np.ndarray:
    """Largest ‖p − p_ref(t)‖ [m] over each control hold, from h_ref_min_hold: ‖e‖ = √(w² − 2 h)."""
    h = _column(log, "h_ref_min_hold")
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.maximum(w * w - 2.0 * h, 0.0))


def obstacle_clearance(log: dict, obstacle) -> np.ndarray:
    """‖p − p_o(t)‖ − Δ_o [m] at each logged control step."""
    t = _column(log, "t")
    p = np.column_stack([_column(log, "x"), _column(log, "y")])
    return np.linalg.norm(p - obstacle.position(t), axis=-1) - obstacle.safe_distance


def along_speed(log: dict) -> np.ndarray:
    """Speed along the nose v·e(θ) [m/s]: negative when the aircraft moves backwards."""
    theta = _column(log, "theta")
    return _column(log, "vx") * np.cos(theta) + _column(log, "vy") * np.sin(theta)


def _phase_spans(log: dict) -> list[tuple[str, float, float]]:
    """(phase, t_start, t_end) of the pushback and hold rows."""
    phases = log.get("phase")
    t = _column(log, "t")
    if not phases or not t.size:
        return []
    spans, start = [], 0
    for k in range(1, len(phases) + 1):
        if k == len(phases) or phases[k] != phases[start]:
            if phases[start] in PHASE_SHADES:
                end = t[k] if k < len(t) else t[-1]
                spans.append((phases[start], float(t[start]), float(end)))
            start = k
    return spans


def _shade(ax, runs, label: bool = True) -> None:
    seen = set()
    for _, log in runs[:1]:  # the phases of the first run (runs compared share a scenario)
        for phase, t0, t1 in _phase_spans(log):
            color, text = PHASE_SHADES[phase]
            ax.axvspan(t0, t1, color=color, alpha=0.12, lw=0, label=text if label and phase not in seen else None)
            seen.add(phase)


# -- figures ----------------------------------------------------------------------------------------
def trajectory_figure(runs, reference, obstacles, w, airport=None):
    """The map beside the corridor view: distance to p_ref(t) against w, and cross-track."""
    fig = plt.figure(figsize=(14, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1, 1.3])
    ax_map = fig.add_subplot(grid[:, 0])
    ax_dist = fig.add_subplot(grid[0, 1])
    ax_cross = fig.add_subplot(grid[1, 1], sharex=ax_dist)
    _draw_map(ax_map, runs, reference, obstacles, w, airport)
    _draw_distance(ax_dist, runs, w)
    _draw_cross_track(ax_cross, runs, w)
    return fig


def clearance_figure(runs, obstacles, w):
    """Corridor margin and obstacle clearances [m] over time."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    _draw_corridor_margin(a1, runs, w)
    _draw_obstacle_clearance(a2, runs, obstacles)
    a1.set_title("clearances on the plant (≥ 0: safe)")
    return fig


def inputs_figure(log, reference=None, title: str = "", *, model=None, units: tuple[str, str] = ("N", "N m")):
    """u_F, u_τ in the model's units with their bounds, speed along the nose with v_ref, actuators."""
    raw = [k for k in ("raw_throttle", "raw_brake_left", "raw_brake_right", "raw_steer_cmd") if k in log]
    rows = 3 + (1 if raw else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(10, 2.4 * rows), sharex=True)
    t = _column(log, "t")
    force_unit, torque_unit = units
    bounds = (None, None) if model is None else ((model.force_min, model.force_max),
                                                 (model.torque_min, model.torque_max))
    for ax, column, unit, color, bound in ((axes[0], "u_F", force_unit, "tab:blue", bounds[0]),
                                           (axes[1], "u_tau", torque_unit, "tab:green", bounds[1])):
        ax.plot(t, _column(log, column), lw=1.0, color=color, label=column.replace("tau", "τ"))
        if bound is not None:
            for value, text in zip(bound, ("lower bound", "upper bound")):
                ax.axhline(value, color="tab:red", ls="--", lw=0.9, label=text)
        ax.set_ylabel(f"{column.replace('tau', 'τ')} [{unit}]")
    axes[2].plot(t, along_speed(log), lw=1.0, color="black", label="speed along the nose")
    if reference is not None and t.size:
        ref = reference.sample(t)
        v_ref = np.sum(np.asarray(ref.velocity) * np.stack([np.cos(ref.theta), np.sin(ref.theta)], axis=-1), axis=-1)
        axes[2].plot(t, v_ref, lw=1.0, ls="--", color="tab:red", label="v_ref")
    axes[2].set_ylabel("speed [m/s]")
    if raw:
        for k in raw:
            axes[3].plot(t, _column(log, k), lw=1.0, label=k[4:])
        axes[3].set_ylabel("actuators [-]")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"inputs {title}".strip())
    for ax in axes:
        _shade(ax, [("run", log)])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="best")
    return fig


# -- panels -----------------------------------------------------------------------------------------
def _paths(reference):
    """(name, Reference) of each part of the run's path: the pushback's and the taxi's, or the one path."""
    parts = getattr(reference, "parts", None)
    return [(name, ref) for name, ref, _ in parts] if parts else [("taxi", reference)]


def _corridor(reference, w):
    smp = reference.samples(max(reference.duration / 2000.0, 0.05))
    tangent = np.stack([np.cos(smp.theta), np.sin(smp.theta)], axis=-1)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=-1)
    return smp.p, smp.p + w * normal, smp.p - w * normal


def _draw_map(ax, runs, reference, obstacles, w, airport):
    if airport is not None:
        segments = [(airport.xy(edge.a), airport.xy(edge.b)) for edge in airport.edges]
        ax.add_collection(LineCollection(segments, colors="0.82", linewidths=1.0, zorder=0))
    centres = []
    for name, ref in _paths(reference):
        centre, left, right = _corridor(ref, w)
        pushback = name == "pushback"
        ax.fill(np.r_[left[:, 0], right[::-1, 0]], np.r_[left[:, 1], right[::-1, 1]],
                color="tab:olive" if pushback else "tab:red", alpha=0.12, lw=0,
                label=f"{'pushback ' if pushback else ''}corridor ±{w:g} m")
        ax.plot(centre[:, 0], centre[:, 1], "--", color="tab:olive" if pushback else "tab:red", lw=1.2,
                label="pushback path (tug)" if pushback else "reference")
        centres.append(centre)
    for i, (name, log) in enumerate(runs):
        ax.plot(log["x"], log["y"], color=COLORS[i % len(COLORS)], lw=1.4, label=name)
    t_end = max((max(log["t"]) for _, log in runs if log["t"]), default=0.0)
    for ob in obstacles:
        for t in np.linspace(0.0, t_end, 6 if any(ob.velocity) else 1):
            c = ob.position(t)
            ax.add_patch(plt.Circle(c, ob.safe_distance, color="tab:orange", alpha=0.25, lw=0))
            ax.plot(*c, "x", color="tab:orange")
    allpts = np.vstack(centres)
    ax.plot(*centres[0][0], "o", color="tab:green", label="start")
    ax.plot(*centres[-1][-1], "s", color="tab:red", label="goal")
    pad = 3 * w
    lo, hi = allpts.min(axis=0) - pad, allpts.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title("trajectory on the airport")
    ax.legend(loc="best", fontsize=7)
    ax.grid(alpha=0.3)


def _draw_distance(ax, runs, w):
    """‖p − p_ref(t)‖ at each control step and its worst over each hold, against w."""
    for i, (name, log) in enumerate(runs):
        t = _column(log, "t")
        color = COLORS[i % len(COLORS)]
        ax.plot(t, _column(log, "tracking_error"), color=color, lw=1.3, label=f"{name}: at control steps")
        worst = worst_distance(log, w)
        if np.any(np.isfinite(worst)):
            ax.plot(t, worst, color=color, lw=0.8, ls=":", label=f"{name}: worst over each hold")
            outside = worst > w
            if np.any(outside):
                ax.fill_between(t, w, worst, where=outside, color="tab:red", alpha=0.35, lw=0,
                                label=f"{name}: outside the corridor")
        missing = ~np.isfinite(_column(log, "h_ref_min_hold")) & np.isfinite(t)
        if np.any(missing):  # no barrier value is no evidence of safety: drawn as a violation
            ax.plot(t[missing], np.full(int(missing.sum()), 1.05 * w), "x", color="tab:red",
                    label=f"{name}: barrier value missing (unsafe)")
    ax.axhline(w, color="tab:red", lw=1.0, label=f"w = {w:g} m")
    _shade(ax, runs)
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("‖p − p_ref(t)‖ [m]")
    ax.set_title("distance to the reference point p_ref(t): what the corridor barrier judges")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)


def _draw_cross_track(ax, runs, w):
    for i, (name, log) in enumerate(runs):
        ax.plot(_column(log, "t"), _column(log, "cross_track"), color=COLORS[i % len(COLORS)], lw=1.2, label=name)
    ax.axhline(0.0, color="tab:red", ls="--", lw=0.8)
    _shade(ax, runs, label=False)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("cross-track d [m] (left +)")
    ax.set_title("distance to the path (cross-track only: not the barrier's quantity)", fontsize=9)
    lim = max(w, float(np.nanmax([np.nanmax(np.abs(_column(lg, "cross_track")), initial=0.0) for _, lg in runs]))
              if runs else w)
    ax.set_ylim(-1.1 * lim, 1.1 * lim)
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)


def _draw_corridor_margin(ax, runs, w):
    for i, (name, log) in enumerate(runs):
        t = _column(log, "t")
        ax.plot(t, w - worst_distance(log, w), color=COLORS[i % len(COLORS)], lw=1.2, label=name)
    ax.axhline(0.0, color="tab:red", lw=1.0)
    _shade(ax, runs)
    ax.set_ylabel("w − ‖p − p_ref(t)‖ [m]")
    ax.set_title("corridor margin, worst over each control hold", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)


def worst_clearance(log: dict, safe_distance: float) -> np.ndarray:
    """Smallest ‖p − p_o‖ − Δ [m] over each control hold, from h_obs_min_hold = ½(d² − Δ²) (exact when
    every obstacle has this Δ)."""
    h = _column(log, "h_obs_min_hold")
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.maximum(2.0 * h + safe_distance**2, 0.0)) - safe_distance


def _draw_obstacle_clearance(ax, runs, obstacles):
    if not obstacles:
        ax.text(0.5, 0.5, "no obstacles", transform=ax.transAxes, ha="center", color="0.5")
    lowest = 0.0
    deltas = {ob.safe_distance for ob in obstacles}
    for i, (name, log) in enumerate(runs):
        t, color = _column(log, "t"), COLORS[i % len(COLORS)]
        for j, ob in enumerate(obstacles):
            clearance = obstacle_clearance(log, ob)
            lowest = min(lowest, float(np.nanmin(clearance, initial=0.0)))
            ax.plot(t, clearance, color=color, lw=1.1, ls=("-", "--", "-.")[j % 3],
                    label=f"{name}: {ob.name} (Δ = {ob.safe_distance:g} m)")
        if len(deltas) == 1:  # one Δ: the hold's worst clearance follows from its smallest barrier value
            worst = worst_clearance(log, next(iter(deltas)))
            lowest = min(lowest, float(np.nanmin(worst, initial=0.0)))
            ax.plot(t, worst, color=color, lw=0.8, ls=":", label=f"{name}: nearest, worst over each hold")
    ax.axhline(0.0, color="tab:red", lw=1.0)
    _shade(ax, runs, label=False)
    if obstacles:  # far away does not matter: show the range where a violation would be seen
        ax.set_ylim(min(-1.0, 1.2 * lowest), 3.0 * max(deltas))
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖p − p_o(t)‖ − Δ [m]")
    ax.set_title("clearance to each obstacle (at the control steps; dotted: worst over each hold)", fontsize=9)
    ax.grid(alpha=0.3)


def _draw_verdict_note(ax, runs, w, obstacles=()):
    """The numbers the verdict rests on, per run, in metres and seconds."""
    ax.axis("off")
    lines = []
    deltas = {ob.safe_distance for ob in obstacles}
    for name, log in runs:
        worst = worst_distance(log, w)
        viol = float(np.nansum(_column(log, "violation_s")))
        h = _column(log, "h_ref_min_hold")
        lines.append(f"{name}: largest ‖p − p_ref(t)‖ {np.nanmax(worst, initial=0.0):.2f} m (w = {w:g} m), "
                     f"min h_ref {np.nanmin(h, initial=np.inf):.2f} m², {viol:.2f} s in violation")
        if len(deltas) == 1:
            clear = float(np.nanmin(worst_clearance(log, next(iter(deltas))), initial=np.inf))
            lines.append(f"    nearest obstacle: {clear:.2f} m beyond Δ = {next(iter(deltas)):g} m")
    ax.text(0.0, 1.0, "\n".join(lines), va="top", fontsize=8, family="monospace", wrap=True)
