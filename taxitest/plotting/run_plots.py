"""Plots of one run and of several runs together, drawn from log.csv columns.

The route is long and the corridor narrow, so besides the map every run is also drawn "unrolled":
along-track distance s against cross-track offset d, where the w-corridor is the band |d| ≤ w.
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


def plot_run(out_dir: Path, log: dict, reference, obstacles, w: float, airport=None, title: str = "") -> list[Path]:
    """trajectory.png, barriers.png and inputs.png in out_dir; returns their paths."""
    out_dir = Path(out_dir)
    paths = [
        _trajectory(out_dir / "trajectory.png", [(title or "run", log)], reference, obstacles, w, airport),
        _barriers(out_dir / "barriers.png", [(title or "run", log)]),
        _inputs(out_dir / "inputs.png", log, title),
    ]
    return paths


def plot_comparison(path: Path, runs: Sequence[tuple[str, dict]], reference, obstacles, w: float, airport=None) -> Path:
    """One figure overlaying runs: map, unrolled corridor view, and h over time (like the paper's Figs. 3-5)."""
    fig = plt.figure(figsize=(13, 9))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.3, 1])
    ax_map = fig.add_subplot(grid[0, 0])
    ax_unrolled = fig.add_subplot(grid[0, 1])
    ax_href = fig.add_subplot(grid[1, 0])
    ax_hobs = fig.add_subplot(grid[1, 1])
    _draw_map(ax_map, runs, reference, obstacles, w, airport)
    _draw_unrolled(ax_unrolled, runs, reference, obstacles, w)
    _draw_h(ax_href, runs, "h_ref_min_hold", "h_ref [m²]")
    _draw_h(ax_hobs, runs, "h_obs_min_hold", "min h_obs [m²]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _trajectory(path, runs, reference, obstacles, w, airport):
    fig, (ax_map, ax_unrolled) = plt.subplots(1, 2, figsize=(14, 6), gridspec_kw={"width_ratios": [1, 1.3]})
    _draw_map(ax_map, runs, reference, obstacles, w, airport)
    _draw_unrolled(ax_unrolled, runs, reference, obstacles, w)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _corridor(reference, w):
    smp = reference.samples(max(reference.duration / 2000.0, 0.05))
    tangent = np.stack([np.cos(smp.theta), np.sin(smp.theta)], axis=-1)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=-1)
    return smp.p, smp.p + w * normal, smp.p - w * normal


def _draw_map(ax, runs, reference, obstacles, w, airport):
    if airport is not None:
        segments = [(airport.xy(edge.a), airport.xy(edge.b)) for edge in airport.edges]
        ax.add_collection(LineCollection(segments, colors="0.82", linewidths=1.0, zorder=0))
    centre, left, right = _corridor(reference, w)
    ax.fill(np.r_[left[:, 0], right[::-1, 0]], np.r_[left[:, 1], right[::-1, 1]], color="tab:red", alpha=0.12,
            lw=0, label=f"corridor ±{w:g} m")
    ax.plot(centre[:, 0], centre[:, 1], "--", color="tab:red", lw=1.2, label="reference")
    for i, (name, log) in enumerate(runs):
        ax.plot(log["x"], log["y"], color=COLORS[i % len(COLORS)], lw=1.4, label=name)
    t_end = max((max(log["t"]) for _, log in runs if log["t"]), default=0.0)
    for ob in obstacles:
        for t in np.linspace(0.0, t_end, 6 if any(ob.velocity) else 1):
            c = ob.position(t)
            ax.add_patch(plt.Circle(c, ob.safe_distance, color="tab:orange", alpha=0.25, lw=0))
            ax.plot(*c, "x", color="tab:orange")
    ax.plot(*centre[0], "o", color="tab:green", label="start")
    ax.plot(*centre[-1], "s", color="tab:red", label="goal")
    pad = 3 * w
    lo, hi = centre.min(axis=0) - pad, centre.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title("trajectory on the airport")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def _draw_unrolled(ax, runs, reference, obstacles, w):
    ax.axhspan(-w, w, color="tab:red", alpha=0.08)
    ax.axhline(w, color="tab:red", lw=0.8)
    ax.axhline(-w, color="tab:red", lw=0.8)
    ax.axhline(0.0, color="tab:red", ls="--", lw=1.0, label="reference")
    for i, (name, log) in enumerate(runs):
        sd = np.array([reference.project(np.array([x, y])) for x, y in zip(log["x"], log["y"])])
        if sd.size:
            ax.plot(sd[:, 0], sd[:, 1], color=COLORS[i % len(COLORS)], lw=1.3, label=name)
    for ob in obstacles:
        s, d = reference.project(ob.position(0.0))
        ax.add_patch(matplotlib.patches.Ellipse((s, d), 2 * ob.safe_distance, 2 * ob.safe_distance, color="tab:orange",
                                                alpha=0.3, lw=0))
        ax.plot(s, d, "x", color="tab:orange")
    ax.set_xlabel("along-track s [m]")
    ax.set_ylabel("cross-track d [m] (left +)")
    ax.set_ylim(-2.5 * w, 2.5 * w)
    ax.set_title("unrolled along the route (corridor: |d| ≤ w)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)


def _draw_h(ax, runs, column, label):
    for i, (name, log) in enumerate(runs):
        values = np.asarray(log.get(column, []), dtype=float)
        if values.size and np.any(np.isfinite(values)):
            ax.plot(log["t"], values, color=COLORS[i % len(COLORS)], lw=1.2, label=name)
    ax.axhline(0.0, color="tab:red", lw=1.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(label)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no obstacles", transform=ax.transAxes, ha="center", color="0.5")


def _barriers(path, runs):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    _draw_h(a1, runs, "h_ref_min_hold", "h_ref [m²] (≥ 0: inside the corridor)")
    _draw_h(a2, runs, "h_obs_min_hold", "min h_obs [m²] (≥ 0: clear of obstacles)")
    a1.set_title("barrier values on the plant (minimum over each control hold)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _inputs(path, log, title):
    raw = [k for k in ("raw_throttle", "raw_brake_left", "raw_brake_right", "raw_steer_cmd") if k in log]
    rows = 3 + (1 if raw else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(10, 2.3 * rows), sharex=True)
    axes[0].plot(log["t"], log["u_F"], lw=1.0)
    axes[0].set_ylabel("u_F [N]")
    axes[1].plot(log["t"], log["u_tau"], lw=1.0, color="tab:green")
    axes[1].set_ylabel("u_τ [N m]")
    axes[2].plot(log["t"], log["speed"], lw=1.0, color="black", label="speed")
    axes[2].set_ylabel("speed [m/s]")
    if raw:
        for k in raw:
            axes[3].plot(log["t"], log[k], lw=1.0, label=k[4:])
        axes[3].set_ylabel("actuators [-]")
        axes[3].legend(fontsize=8, ncol=4)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"inputs {title}".strip())
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
