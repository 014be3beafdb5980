"""Traffic real-time factor: two aircraft on JSBSim in one loop (simulated seconds per wall second).

Runs the KLAF crossing (two c172p on JSBSim at 120 Hz under MPC-CBF at 10 Hz, conflict resolution on) as
shipped, and once more with both aircraft moving from t = 0, through taxitest.experiment (plots off), and
prints per run the simulated time, the aircraft-seconds simulated (each aircraft from its start to its
goal), wall time, real-time factor and the controllers' step time. Target: >= 10x real time for the
two-aircraft run (issue 14).

    python benchmarks/bench_traffic.py [SCENARIO ...]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [
    ("scenarios/traffic/klaf_crossing.toml", []),
    ("scenarios/traffic/klaf_crossing.toml", ["traffic[0].start_time=0.0"]),
]
TARGET_RTF = 10.0


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_closed_loop import machine

    import taxitest.control.mpc_cbf  # noqa: F401  (import cvxpy before timing)
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    runs = [(p, []) for p in argv] or DEFAULT
    print(f"machine: {machine()}")
    print(f"{'scenario':42s} {'status':13s} {'sim [s]':>8s} {'ac-s':>7s} {'wall [s]':>8s} {'RTF':>6s} "
          f"{'step med':>9s}")
    worst = None
    with tempfile.TemporaryDirectory() as tmp:
        for k, (path, overrides) in enumerate(runs):
            scenario = load_scenario(ROOT / path, overrides)
            t0 = time.perf_counter()
            result = run_scenario(scenario, Path(tmp) / f"{k}-{scenario.name}", progress=False, plots=False)
            setup = time.perf_counter() - t0 - result.outcome.wall_s
            m, o = result.metrics, result.outcome
            each = [m["ego"]] + list(m.get("traffic", {}).values())
            aircraft_s = sum((a.get("stopped_at_s") or 0.0) - (a.get("start_time_s") or 0.0) for a in each)
            rtf = o.stopped_at / o.wall_s
            worst = rtf if worst is None else min(worst, rtf)
            label = scenario.name + (" (both from t = 0)" if overrides else "")
            print(f"{label:42s} {o.status:13s} {o.stopped_at:8.1f} {aircraft_s:7.1f} {o.wall_s:8.2f} {rtf:6.1f} "
                  f"{m['solve_ms_median']:7.2f}ms   (set-up {setup:.2f} s)")
    print(f"target: >= {TARGET_RTF:g}x real time; slowest run {worst:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
