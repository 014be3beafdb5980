"""Writes a run's results folder as it goes: log.csv one row per control step, flushed every row,
so a run that stops early keeps everything it logged.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from taxitest.interfaces import StepRecord

BASE_COLUMNS = (
    "t", "x", "y", "vx", "vy", "theta", "omega", "speed", "x_est", "y_est", "theta_est", "speed_est", "u_F", "u_tau",
    "x_ref", "y_ref", "theta_ref", "h_ref", "h_obs_min", "h_ref_min_hold", "h_obs_min_hold", "violation_s",
    "cross_track", "tracking_error", "solve_ms", "status", "feasible", "slack", "correction", "active",
)


class CsvRecorder:
    """Call as on_step(record, stats) from the loop; raw plant values become raw_<name> columns."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.unlink(missing_ok=True)  # a log left by an earlier run in this folder must not pass for this one
        self._fh = None
        self._writer = None
        self._raw_keys: list[str] = []
        self.rows = 0

    def __call__(self, record: StepRecord, stats) -> None:
        if self._writer is None:
            self._raw_keys = sorted(k for k, v in record.raw.items() if isinstance(v, (int, float, str, bool)))
            self._fh = open(self.path, "w", newline="")
            self._writer = csv.writer(self._fh)
            self._writer.writerow(list(BASE_COLUMNS) + [f"raw_{k}" for k in self._raw_keys])
        x, u, info = record.x, record.u, record.info
        e = x if record.x_est is None else record.x_est  # what the controller saw
        row = [
            record.t, x[0], x[1], x[2], x[3], x[4], x[5], math.hypot(x[2], x[3]),
            e[0], e[1], e[4], math.hypot(e[2], e[3]), u[0], u[1],
            record.p_ref[0], record.p_ref[1], record.theta_ref, record.h_ref, _finite(record.h_obs_min),
            stats.h_ref_min, _finite(stats.h_obs_min), stats.violation_s,
            record.cross_track, math.hypot(x[0] - record.p_ref[0], x[1] - record.p_ref[1]),
            info.solve_ms, info.status, int(info.feasible), info.slack, info.correction, " ".join(info.active),
        ]
        row += [record.raw.get(k, "") for k in self._raw_keys]
        self._writer.writerow([_fmt(v) for v in row])
        self._fh.flush()
        self.rows += 1

    def close(self):
        if self._fh is not None:
            self._fh.close()


def _finite(v: float) -> float:
    return v if math.isfinite(v) else float("nan")


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.9g}"
    return v


def read_log(path: Path) -> dict[str, list]:
    """log.csv as columns; numbers as floats, empty cells as NaN, text columns as strings."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return {}
        rows = list(reader)
    columns: dict[str, list] = {}
    for i, name in enumerate(header):
        values = [r[i] if i < len(r) else "" for r in rows]
        try:
            columns[name] = [float(v) if v != "" else math.nan for v in values]
        except ValueError:
            columns[name] = values
    return columns
