"""Traffic figures, drawn from the logs: every vehicle on the airport map, and each pair's separation over time.

traffic_map.png: the taxiways, each vehicle's path on its plant states (solid) and reference (dashed) with
time marks every `mark_s` seconds (same-numbered marks are simultaneous), the holds that conflict resolution
planned, and the closest moment of the closest pair with both bounding discs.
separation.png: each pair's least distance over time (per window of separation.csv) against its Δ.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
          "tab:red", "black")


def plot_traffic_map(path: Path, logs: dict[str, dict], references: dict[str, object], airport=None, *,
                     radii: dict[str, float] | None = None, holds=(), closest=None, mark_s: float = 20.0,
                     title: str = "") -> Path:
    """logs: name -> log columns (t, x, y); references: name -> reference (None for ground vehicles);
    holds: HoldDecision dicts with the hold point's "xy" [m]; closest: (a, b, t [s]) of the closest approach."""
    fig, ax = plt.subplots(figsize=(12, 9))
    if airport is not None:
        from taxitest.plotting.airport_plots import draw_network, draw_runways

        draw_runways(ax, airport)
        draw_network(ax, airport, color="0.75", lw=0.7, names=False)
    extent = []
    for i, (name, log) in enumerate(logs.items()):
        color = COLORS[i % len(COLORS)]
        x, y, t = (np.asarray(log.get(k, []), dtype=float) for k in ("x", "y", "t"))
        ref = references.get(name)
        if ref is not None:
            smp = ref.samples(max(ref.duration / 1500.0, 0.05))
            ax.plot(smp.p[:, 0], smp.p[:, 1], "--", color=color, lw=0.9, alpha=0.7)
            extent.append(smp.p)
        if x.size:
            ax.plot(x, y, color=color, lw=1.8, label=name)
            ax.plot(x[0], y[0], "o", color=color, ms=6)
            ax.plot(x[-1], y[-1], "s", color=color, ms=6)
            extent.append(np.column_stack([x, y]))
            for tm in np.arange(math.ceil(t[0] / mark_s) * mark_s, t[-1], mark_s):
                j = int(np.searchsorted(t, tm))
                if j < x.size:
                    ax.plot(x[j], y[j], ".", color=color, ms=5)
                    ax.annotate(f"{tm:.0f}", (x[j], y[j]), xytext=(3, 3), textcoords="offset points", fontsize=6,
                                color=color)
    for h in holds:
        p = h.get("xy")
        if p is not None:
            ax.plot(*p, "X", color="tab:red", ms=9, zorder=5)
            ax.annotate(f"{h['aircraft']} holds {h['duration_s']:.0f} s\nat {h['node']} (t = {h['t_stop_s']:.0f} s)",
                        p, xytext=(6, -14), textcoords="offset points", fontsize=7, color="tab:red")
    if closest is not None and radii:
        a, b, tc = closest
        points = []
        for name in (a, b):
            log = logs.get(name, {})
            t = np.asarray(log.get("t", []), dtype=float)
            if t.size:
                p = np.array([np.interp(tc, t, log["x"]), np.interp(tc, t, log["y"])])
                points.append(p)
                ax.add_patch(plt.Circle(p, radii.get(name, 0.0), color="tab:red", alpha=0.15, lw=0))
        if len(points) == 2:
            d = float(np.linalg.norm(points[1] - points[0]))
            ax.plot(*np.array(points).T, "-", color="tab:red", lw=1.0)
            ax.annotate(f"closest: {a}–{b} {d:.1f} m at t = {tc:.1f} s", points[0], xytext=(6, 8),
                        textcoords="offset points", fontsize=7, color="tab:red")
    if extent:
        pts = np.vstack(extent)
        lo, hi = pts.min(axis=0) - 40.0, pts.max(axis=0) + 40.0
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title(title or f"traffic: plant states (solid), references (dashed), marks every {mark_s:g} s")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_separation(path: Path, windows: dict[str, list], safe: dict[str, float], title: str = "") -> Path:
    """windows: columns of separation.csv (t and one column per pair); safe: pair -> Δ [m]."""
    fig, ax = plt.subplots(figsize=(11, 5))
    t = np.asarray(windows.get("t", []), dtype=float)
    for i, (pair, delta) in enumerate(safe.items()):
        color = COLORS[i % len(COLORS)]
        d = np.asarray(windows.get(pair, []), dtype=float)
        if d.size:
            ax.plot(t, d, color=color, lw=1.3, label=f"{pair} (Δ = {delta:.1f} m)")
        ax.axhline(delta, color=color, ls="--", lw=0.9)
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("least distance in each window [m] (dashed: Δ of the pair)")
    ax.set_title(title or "separation between every pair on plant states")
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
