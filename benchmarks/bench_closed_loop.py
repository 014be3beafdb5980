"""Closed-loop real-time factor (simulated seconds per wall second) on the KLAF paper route.

Runs whole scenarios through taxitest.experiment (plots off) and prints, per scenario, the
simulated time, wall time, real-time factor and the controller's step time (median, p95).
Targets: >= 20x for MPC-CBF on the unicycle plant (issue 3), >= 30x for MPC-CBF at 10 Hz on the
JSBSim c172p at 120 Hz (issue 4).

    python benchmarks/bench_closed_loop.py [SCENARIO ...]
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [
    "scenarios/klaf_mpc_none.toml",
    "scenarios/klaf_mpc_crosswind_obstacles.toml",
    "scenarios/klaf_pid_none.toml",
    "scenarios/jsbsim/klaf_c172p_mpc_none.toml",
    "scenarios/jsbsim/klaf_c172p_mpc_crosswind_obstacles.toml",
]


def machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}"


def main(paths: list[str]) -> int:
    sys.path.insert(0, str(ROOT))
    import taxitest.control.mpc_cbf  # noqa: F401  (import cvxpy before timing)
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    print(f"machine: {machine()}")
    print(f"{'scenario':45s} {'status':13s} {'sim [s]':>8s} {'wall [s]':>8s} {'RTF':>6s} {'step med':>9s} {'p95':>7s}")
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            scenario = load_scenario(ROOT / path)
            t0 = time.perf_counter()
            result = run_scenario(scenario, Path(tmp) / scenario.name, progress=False, plots=False)
            wall = time.perf_counter() - t0
            m = result.metrics
            sim = result.outcome.stopped_at
            print(f"{scenario.name:45s} {result.outcome.status:13s} {sim:8.1f} {result.outcome.wall_s:8.2f} "
                  f"{sim / result.outcome.wall_s:6.1f} {m['solve_ms_median']:7.2f}ms {m['solve_ms_p95']:5.2f}ms"
                  f"   (with set-up {wall:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:] or DEFAULT))
