"""JSBSim plant cost: CPU µs per plant step (bare fdm.run vs plant + adapter), their ratio, and the plant-only
real-time factor, calm and in the paper's constant crosswind (the wind load is written every step).

Run: .venv/bin/python benchmarks/bench_jsbsim.py. CPU time (process_time), median of REPEATS runs of SECONDS
simulated each; the bare fdm.run loop runs the same FGFDMExec after the plant's run. Compare the ratio (the
machine's speed swings between minutes). The closed-loop factor with MPC-CBF at 10 Hz is the runner's benchmark
(benchmarks/bench_closed_loop.py); this one measures the plant side of that budget.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

from taxitest.aircraft import load_aircraft
from taxitest.frames import LocalFrame
from taxitest.interfaces import Pose
from taxitest.plants.crosswind import WindSpec
from taxitest.plants.jsbsim_plant import JsbsimPlant

SECONDS = 30.0
REPEATS = 5
WINDS = {"calm": WindSpec(), "crosswind": WindSpec("constant_force", accel_xy=(-1.5, 0.0))}


def once(name: str, wind: WindSpec) -> tuple[float, float, float]:
    """(reset [ms], plant step [µs], bare fdm.run [µs]), CPU time."""
    plant = JsbsimPlant(load_aircraft(name), LocalFrame(40.4123, -86.9368), 185.0, wind=wind)
    t0 = time.process_time()
    state = plant.reset(Pose(0.0, 0.0, 0.0))
    reset_ms = (time.process_time() - t0) * 1e3
    n = int(SECONDS / plant.dt)
    u = np.zeros(2)
    t0 = time.process_time()
    for k in range(n):
        if k % 12 == 0:  # a 10 Hz speed/yaw-rate outer loop, like a controller
            plant.begin_hold()
            v = state.x[2] * math.cos(state.x[4]) + state.x[3] * math.sin(state.x[4])
            u = np.array([np.clip(3.0 - v, -2, 1.5), np.clip(0.5 * (0.05 * (k > n // 2) - state.x[5]), -0.5, 0.5)])
        state = plant.step(u)
    plant_us = (time.process_time() - t0) / n * 1e6
    fdm = plant.fdm
    t0 = time.process_time()
    for _ in range(n):
        fdm.run()
    bare_us = (time.process_time() - t0) / n * 1e6
    return reset_ms, plant_us, bare_us


def bench(name: str, wind_name: str) -> None:
    runs = [once(name, WINDS[wind_name]) for _ in range(REPEATS)]
    reset_ms, plant_us, bare_us = (statistics.median(r[i] for r in runs) for i in range(3))
    extra_us = statistics.median(r[1] - r[2] for r in runs)
    ratio = statistics.median(r[1] / r[2] for r in runs)
    print(f"{name:6s} {wind_name:9s} reset {reset_ms:6.1f} ms | bare fdm.run {bare_us:5.1f} µs | plant+adapter "
          f"{plant_us:5.1f} µs (+{extra_us:4.1f}, x{ratio:4.2f}) | plant-only {1e6 / 120 / plant_us:5.0f}x real time")


if __name__ == "__main__":
    print(f"CPU time per step, median of {REPEATS}; load average {os.getloadavg()[0]:.2f}")
    for aircraft in ("c172p", "737"):
        for wind in WINDS:
            bench(aircraft, wind)
