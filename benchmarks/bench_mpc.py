"""Time per MPC-CBF step (linearise + update + solve) in a closed loop on the unicycle plant.

Run: .venv/bin/python benchmarks/bench_mpc.py [--steps 300] [--backend direct|cvxpy]
Prints median and p95 [ms] for N = 20 and 60 with 0, 2 and 5 obstacles, and the machine.
The first step (compile-time map + a few SQP iterations) is excluded.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from taxitest.control.mpc_cbf import MpcCbf
from taxitest.dynamics import ModelParams
from taxitest.interfaces import Pose
from taxitest.obstacles import Obstacle
from taxitest.plants.unicycle import UnicyclePlant
from taxitest.reference import build_reference


def _obstacles(count: int) -> list[Obstacle]:
    """Beside the route, alternating sides, 9 m off the centreline like the authors' placement."""
    return [Obstacle(f"o{i}", (30.0 + 25.0 * i, 9.0 if i % 2 == 0 else -9.0)) for i in range(count)]


def closed_loop_times(horizon: int, n_obstacles: int, steps: int, backend: str) -> tuple[np.ndarray, int]:
    model = ModelParams(max_yaw_rate=0.6)
    reference = build_reference(np.array([[0.0, 0.0], [160.0, 0.0], [160.0, 120.0]]), turn_radius=5.0, speed=3.0)
    mpc = MpcCbf(model, reference, _obstacles(n_obstacles), horizon=horizon, backend=backend)
    plant = UnicyclePlant(model, dt=0.01)
    state = plant.reset(Pose(0.0, 0.0, 0.0, 0.0))
    times, failures = [], 0
    for _ in range(steps):
        u, info = mpc.make_step(state.t, state.x)
        times.append(info.solve_ms)
        failures += not info.status.startswith("optimal")
        for _ in range(10):
            state = plant.step(u)
    return np.array(times[1:]), failures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--backend", choices=("direct", "cvxpy"), default="direct")
    args = parser.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, {platform.system()} {platform.release()}")
    print(f"backend: {args.backend}; {args.steps} closed-loop steps at dt = 0.1 s on a straight + 90° turn route")
    print(f"{'N':>4} {'obstacles':>9} {'median ms':>10} {'p95 ms':>8} {'max ms':>8} {'not optimal':>11}")
    for horizon in (20, 60):
        for count in (0, 2, 5):
            times, failures = closed_loop_times(horizon, count, args.steps, args.backend)
            print(f"{horizon:>4} {count:>9} {np.median(times):>10.2f} {np.percentile(times, 95):>8.2f} "
                  f"{times.max():>8.2f} {failures:>11}")


if __name__ == "__main__":
    main()
