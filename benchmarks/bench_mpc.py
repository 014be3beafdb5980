"""CPU time per MPC-CBF step (linearise + update + solve) in a closed loop over the whole KLAF paper route.

The route, reference and model are those of scenarios/klaf_mpc_none.toml (Purdue University Hangar 1 to
runway 28: 688 m with its turns, v_ref 3 m/s, stopping at the hold point); the unicycle plant at 100 Hz
under the controller's 10 Hz hold, from the start until the reference ends. Obstacles: 0, 2 or 5, static,
9 m beside the route at evenly spaced points, alternating sides. Printed per horizon and obstacle count:
median, p95 and max CPU time of a step [ms], the bare Clarabel re-solve of the same QPs (every 10th QP of
the run, ClarabelQP.resolve, nothing updated) and the step's share spent there; the steps whose QP was
not solved optimally and the steps whose plan needed CBF slack (the soft rows gave way). The first step
(a few SQP rounds) is left out of the times.

    python benchmarks/bench_mpc.py [--backend direct|cvxpy] [--horizons 20,60] [--obstacles 0,2,5]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taxitest.control.mpc_cbf import MpcCbf  # noqa: E402
from taxitest.obstacles import Obstacle  # noqa: E402
from taxitest.plants.unicycle import UnicyclePlant  # noqa: E402
from taxitest.scenario import load_scenario  # noqa: E402
from taxitest.scenario.build import build_parts  # noqa: E402

SCENARIO = ROOT / "scenarios" / "klaf_mpc_none.toml"
SAMPLE_EVERY = 10
REPEATS = 5


def route_obstacles(reference, count: int) -> list[Obstacle]:
    """count static obstacles 9 m beside the route at evenly spaced times, alternating left and right."""
    times = reference.duration * (np.arange(count) + 1.0) / (count + 1.0)
    out = []
    for i, t in enumerate(times):
        s = reference.sample(np.array([t]))
        side = 1.0 if i % 2 == 0 else -1.0
        normal = np.array([-np.sin(s.theta[0]), np.cos(s.theta[0])])
        out.append(Obstacle(f"o{i}", tuple(s.p[0] + side * 9.0 * normal)))
    return out


def closed_loop(parts, horizon: int, count: int, backend: str) -> dict:
    model = parts.aircraft.model
    c = parts.scenario.controller
    mpc = MpcCbf(model, parts.reference, route_obstacles(parts.reference, count), w=c.w, options=c.options,
                 horizon=horizon, backend=backend)
    plant = UnicyclePlant(model, dt=0.01)
    state = plant.reset(parts.start)
    thetas, solves = [], [0]
    qp = getattr(mpc, "_qp", None)
    if qp is not None:
        solve = qp.solve

        def sampled():
            if solves[0] % SAMPLE_EVERY == 0:
                thetas.append(qp.theta.copy())
            solves[0] += 1
            return solve()

        qp.solve = sampled
    times, not_optimal, slack = [], 0, 0
    for _ in range(int(parts.reference.duration / mpc.dt)):
        c0 = time.process_time()
        u, info = mpc.make_step(state.t, state.x)
        times.append(time.process_time() - c0)
        not_optimal += not info.status.startswith("optimal")
        slack += info.slack > 1e-6
        for _ in range(10):
            state = plant.step(u)
    qps = solves[0]
    floor = 0.0
    if qp is not None:
        for theta in thetas:
            qp.theta[:] = theta
            solve()  # the unwrapped solve: loads the sample's data, not counted as one of the run's QPs
            c0 = time.process_time()
            for _ in range(REPEATS):
                qp.resolve()
            floor += (time.process_time() - c0) / REPEATS
        floor /= max(len(thetas), 1)
    steps = np.array(times[1:]) * 1e3
    return {"steps": steps, "not_optimal": not_optimal, "slack": slack, "floor_ms": floor * 1e3,
            "qps_per_step": qps / len(times), "end": float(np.linalg.norm(state.x[:2] - parts.goal))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("direct", "cvxpy"), default="direct")
    ap.add_argument("--horizons", default="20,60")
    ap.add_argument("--obstacles", default="0,2,5")
    args = ap.parse_args()
    parts = build_parts(load_scenario(SCENARIO))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.machine()} {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"load average {load:.2f}")
    print(f"backend {args.backend}; the whole route of {SCENARIO.name} ({parts.reference.length:.0f} m, "
          f"{parts.reference.duration:.0f} s, its turns included), CPU time per step")
    print(f"{'N':>4} {'obstacles':>9} {'median ms':>10} {'p95 ms':>8} {'max ms':>8} {'solve ms':>9} {'share':>6} "
          f"{'QPs/step':>8} {'not optimal':>11} {'slack steps':>11} {'to goal m':>9}")
    for horizon in (int(h) for h in args.horizons.split(",")):
        for count in (int(c) for c in args.obstacles.split(",")):
            r = closed_loop(parts, horizon, count, args.backend)
            med = float(np.median(r["steps"]))
            share = r["floor_ms"] * r["qps_per_step"] / med if r["floor_ms"] else float("nan")
            print(f"{horizon:>4} {count:>9} {med:>10.2f} {np.percentile(r['steps'], 95):>8.2f} "
                  f"{r['steps'].max():>8.2f} {r['floor_ms']:>9.3f} {100 * share:>5.1f}% {r['qps_per_step']:>8.2f} "
                  f"{r['not_optimal']:>11} {r['slack']:>5}/{len(r['steps']) + 1:<5} {r['end']:>9.1f}")
    print("share: the bare solve x QPs per step over the median step; a loaded machine lowers every figure")


if __name__ == "__main__":
    main()
