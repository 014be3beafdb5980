"""Whether two batches of runs came out the same: `python tools/same_outcomes.py BEFORE AFTER [--tol 1e-9]`.

BEFORE and AFTER are `taxitest batch --out` folders (one results folder per run). For every run in BEFORE,
the run of the same name in AFTER must have the same metrics.json and log.csv: strings and booleans
equal, numbers within tol relative to max(1, |before|), except the wall-clock timings (solve times,
wall_s, real_time_factor), which no refactoring keeps. It prints one line per run with the largest
relative difference of its metrics and of its log, and exits 1 when a run differs or is missing.
For a refactoring that must not change what the runs do (run BEFORE from main, AFTER from the branch).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

TIMINGS = {"solve_ms_median", "solve_ms_p95", "solve_ms_max", "wall_s", "real_time_factor", "solve_ms"}


def difference(before, after) -> float:
    """0 when equal, the relative difference |a − b| / max(1, |a|) of two numbers, inf when unlike."""
    if isinstance(before, bool) or isinstance(after, bool) or isinstance(before, str) or isinstance(after, str):
        return 0.0 if before == after else math.inf
    if before is None or after is None:
        return 0.0 if before is after else math.inf
    if isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            return math.inf
        return max((difference(a, b) for a, b in zip(before, after)), default=0.0)
    a, b = float(before), float(after)
    if math.isnan(a) and math.isnan(b) or a == b:
        return 0.0
    return abs(a - b) / max(1.0, abs(a))


def _cell(text: str):
    try:
        return float(text) if text else None
    except ValueError:
        return text


def metrics_difference(before: dict, after: dict) -> tuple[float, str]:
    """(largest difference, the key where it is) over the keys of either metrics.json, timings aside."""
    worst, where = 0.0, ""
    for key in sorted(set(before) | set(after)):
        if key in TIMINGS:
            continue
        d = difference(before.get(key), after.get(key)) if key in before and key in after else math.inf
        if d > worst:
            worst, where = d, key
    return worst, where


def log_difference(before: Path, after: Path) -> tuple[float, str]:
    """(largest difference, "column@row") over every cell of two log.csv files, timings aside."""
    with open(before, newline="") as fa, open(after, newline="") as fb:
        rows_a, rows_b = list(csv.reader(fa)), list(csv.reader(fb))
    if not rows_a or not rows_b or rows_a[0] != rows_b[0] or len(rows_a) != len(rows_b):
        return math.inf, "header or row count"
    header = rows_a[0]
    worst, where = 0.0, ""
    for i, (ra, rb) in enumerate(zip(rows_a[1:], rows_b[1:]), start=1):
        for name, a, b in zip(header, ra, rb):
            if name in TIMINGS:
                continue
            d = difference(_cell(a), _cell(b))
            if d > worst:
                worst, where = d, f"{name}@{i}"
    return worst, where


def compare(before: Path, after: Path, tol: float) -> list[tuple[str, float, str, float, str, bool]]:
    """(run, metrics difference, key, log difference, cell, same) for every run folder in before."""
    out = []
    for run in sorted(p for p in before.iterdir() if (p / "metrics.json").is_file()):
        other = after / run.name
        if not (other / "metrics.json").is_file():
            out.append((run.name, math.inf, "missing", math.inf, "missing", False))
            continue
        m, key = metrics_difference(json.loads((run / "metrics.json").read_text()),
                                    json.loads((other / "metrics.json").read_text()))
        g, cell = log_difference(run / "log.csv", other / "log.csv")
        out.append((run.name, m, key, g, cell, m <= tol and g <= tol))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--tol", type=float, default=1e-9, help="largest relative difference allowed (default 1e-9)")
    args = p.parse_args(argv)
    rows = compare(args.before, args.after, args.tol)
    if not rows:
        print(f"same_outcomes: no results folders in {args.before}", file=sys.stderr)
        return 2
    for name, m, key, g, cell, same in rows:
        print(f"{name:40s} metrics {m:9.2e} {key:24s} log {g:9.2e} {cell:28s} {'same' if same else 'DIFFERENT'}")
    different = sum(1 for r in rows if not r[-1])
    print(f"{len(rows) - different} of {len(rows)} runs the same within {args.tol:g}")
    return 1 if different else 0


if __name__ == "__main__":
    raise SystemExit(main())
