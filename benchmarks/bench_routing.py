"""Routing benchmark: import KORD's groundnet (1415 nodes, 3256 arcs), build the turn-feasible graph,
and time route queries between random pairs of nodes that a route connects (pairs are drawn at random and
those without a turn-feasible route are set aside and counted: a query that finds nothing is not a route
query). Targets (2-core machine): import + graph build < 0.2 s, a route query < 20 ms. Prints median and
p95 and the machine."""

from __future__ import annotations

import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from taxitest.airport.loading import import_airport
from taxitest.errors import InputError
from taxitest.routing import RoutePlanner

SHARED_AIRPORTS = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "airports"
KORD = SHARED_AIRPORTS / "large" / "KORD.groundnet.terrasync-main.xml"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def percentiles(xs) -> str:
    xs = sorted(xs)
    p95 = xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]
    return f"median {statistics.median(xs) * 1e3:.1f} ms, p95 {p95 * 1e3:.1f} ms (n={len(xs)})"


def main(repeats: int = 5, queries: int = 200) -> None:
    if not KORD.is_file():
        print(f"skipped: {KORD} not found")
        return
    print(f"machine: nproc {os.cpu_count()}, {cpu_model()}, Python {platform.python_version()}")
    imports, builds, totals = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        airport = import_airport([KORD])
        t1 = time.perf_counter()
        planner = RoutePlanner(airport, 25.0, 120.0)  # 737-like limits
        t2 = time.perf_counter()
        imports.append(t1 - t0)
        builds.append(t2 - t1)
        totals.append(t2 - t0)
    g = planner.graph
    print(f"KORD: {len(airport.nodes)} nodes, {len(airport.edges)} edges; turn graph {g.number_of_nodes()} nodes, "
          f"{g.number_of_edges()} arcs, {g.graph['tight_edges']} tight edges")
    print(f"import:               {percentiles(imports)}")
    print(f"turn graph build:     {percentiles(builds)}")
    print(f"import + build:       {percentiles(totals)}   target < 200 ms")
    rng = np.random.default_rng(1)
    ids = list(airport.nodes)
    found, unconnected, drawn = [], [], 0
    while len(found) < queries and drawn < 50 * queries:
        a, b = rng.choice(len(ids), 2, replace=False)
        drawn += 1
        t0 = time.perf_counter()
        try:
            planner.plan(ids[a], ids[b])
        except InputError:
            unconnected.append(time.perf_counter() - t0)
            continue
        found.append(time.perf_counter() - t0)
    print(f"route query:          {percentiles(found)}   target < 20 ms (connected pairs)")
    if unconnected:
        print(f"no route (set aside): {percentiles(unconnected)}   ({len(unconnected)} of {drawn} pairs drawn)")


if __name__ == "__main__":
    main()
