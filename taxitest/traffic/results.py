"""Traffic results: separation.csv (each pair's least distance and unsafe time per window) and the traffic
part of metrics.json, computed from that file alone.

separation.csv columns: t (window start [s]), then per pair `<a>~<b>` (least distance over the window's
plant steps [m]; empty when a distance was not finite) and `<a>~<b> violation_s` (time closer than Δ or not
finite [s]). It is written as the run goes (one flushed row per window), so a run that stops early keeps it.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

VIOLATION = " violation_s"


class SeparationWriter:
    """Appends the monitor's finished windows to separation.csv; call write(monitor) after each flush."""

    def __init__(self, path: Path, pairs: list[str]):
        self.path = Path(path)
        self.path.unlink(missing_ok=True)  # a file left by an earlier run in this folder must not pass for this one
        self.pairs = list(pairs)
        self._fh = open(self.path, "w", newline="")
        self._writer = csv.writer(self._fh)
        self._writer.writerow(["t"] + [c for p in self.pairs for c in (p, p + VIOLATION)])
        self._fh.flush()
        self._written = 0
        self.rows = 0

    def write(self, windows: list[tuple[float, dict[str, tuple[float, float]]]]) -> None:
        new = windows[self._written:]
        for start, row in new:
            cells = [f"{start:.9g}"]
            for p in self.pairs:
                least, unsafe = row.get(p, (math.inf, 0.0))
                cells += ["" if not math.isfinite(least) else f"{least:.9g}", f"{unsafe:.9g}"]
            self._writer.writerow(cells)
        if new:
            self._fh.flush()
        self._written = len(windows)
        self.rows += len(new)

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def read_separation(path: Path) -> dict[str, list[float]]:
    """separation.csv as columns of floats (an empty cell: NaN), read as log.csv is."""
    from taxitest.recorder import read_log

    return read_log(path)


def separation_metrics(columns: dict[str, list[float]], safe: dict[str, float]) -> dict:
    """From separation.csv's columns and each pair's Δ [m]: per pair least distance, margin (least − Δ; None
    and unsafe when a distance was not finite or the pair was never evaluated), unsafe time; and the least
    separation of all pairs (min_separation_m) with its margin."""
    t = np.asarray(columns.get("t", []), dtype=float)
    out, least_all = {}, None
    for pair, delta in safe.items():
        d = np.asarray(columns.get(pair, []), dtype=float)
        unsafe = float(np.nansum(np.asarray(columns.get(pair + VIOLATION, []), dtype=float)))
        finite = d.size > 0 and bool(np.all(np.isfinite(d)))
        least = float(np.min(d)) if finite else None
        at = float(t[int(np.argmin(d))]) if finite and t.size == d.size else None
        margin = least - delta if least is not None else None
        out[pair] = {"min_distance_m": least, "safe_distance_m": delta, "margin_m": margin, "window_s": at,
                     "violation_s": unsafe, "evaluated": d.size > 0, "finite": finite}
        if least is not None and (least_all is None or least < least_all):
            least_all = least
    unsafe_any = any(not v["finite"] or v["margin_m"] is None or v["margin_m"] < 0 or v["violation_s"] > 0
                     for v in out.values())
    return {"min_separation_m": least_all, "min_separation_margin_m": _least_margin(out), "separation": out,
            "separation_safe": not unsafe_any}


def _least_margin(pairs: dict) -> float | None:
    """The least margin of all pairs; None when some pair has none (not finite or never evaluated)."""
    margins = [v["margin_m"] for v in pairs.values()]
    if not margins or any(m is None for m in margins):
        return None
    return float(min(margins))
