"""Time per MPC-CBF step on the paper's crosswind scenario: one linearisation, SQP to convergence, IPOPT.

Run on an idle machine: .venv/bin/python benchmarks/bench_solvers.py [--scenario FILE] [--duration S]
Runs the scenario (default scenarios/klaf_mpc_crosswind.toml, the whole KLAF route) with each solver at
N = 20 and N = 60 and prints the median and p95 of the logged per-step time (linearise + update + solve,
all rounds of the step) [ms], the median rounds or IPOPT iterations, and whether the run was safe. The
first step is excluded. These are the figures of README "Results" (solve times).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
from pathlib import Path

import numpy as np

from taxitest.experiment import run_scenario
from taxitest.metrics import is_safe
from taxitest.recorder import read_log
from taxitest.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SOLVERS = (("1 linearisation", []), ("SQP ≤ 20", ["controller.sqp_iterations=20"]),
           ("IPOPT", ['controller.solver="ipopt"']))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "klaf_mpc_crosswind.toml"))
    parser.add_argument("--duration", type=float, default=0.0, help="simulated seconds (default: the whole route)")
    args = parser.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, {platform.system()} {platform.release()}")
    print(f"scenario: {args.scenario}")
    print(f"{'N':>3} {'solver':<16} {'median ms':>10} {'p95 ms':>8} {'iterations':>10} {'safe':>5}")
    for horizon in (20, 60):
        for label, overrides in SOLVERS:
            sets = overrides + [f"controller.horizon={horizon}"]
            sets += [f"duration={args.duration}"] if args.duration else []
            scenario = load_scenario(args.scenario, sets)
            with tempfile.TemporaryDirectory() as out:
                result = run_scenario(scenario, Path(out), progress=False, plots=False)
                log = read_log(Path(out) / "log.csv")
            ms = np.asarray(log["solve_ms"][1:])
            iterations = np.median(log["iterations"][1:])
            print(f"{horizon:>3} {label:<16} {np.median(ms):>10.2f} {np.percentile(ms, 95):>8.2f} {iterations:>10g} "
                  f"{'yes' if is_safe(result.metrics) else 'no':>5}")


if __name__ == "__main__":
    main()
