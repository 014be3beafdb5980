"""JSBSim plant cost: µs per plant step (bare fdm.run vs plant + adapter) and the plant-only real-time factor.

Run: .venv/bin/python benchmarks/bench_jsbsim.py. The closed-loop factor with MPC-CBF at 10 Hz is the
runner's benchmark (it composes a scenario); this one measures the plant side of that budget.
"""

from __future__ import annotations

import math
import time

import numpy as np

from taxitest.aircraft import load_aircraft
from taxitest.frames import LocalFrame
from taxitest.interfaces import Pose
from taxitest.plants.jsbsim_plant import JsbsimPlant

SECONDS = 60.0


def bench(name: str) -> None:
    ac = load_aircraft(name)
    plant = JsbsimPlant(ac, LocalFrame(40.4123, -86.9368), 185.0)
    t0 = time.perf_counter()
    state = plant.reset(Pose(0.0, 0.0, 0.0))
    reset_ms = (time.perf_counter() - t0) * 1e3
    n = int(SECONDS / plant.dt)
    u = np.zeros(2)
    t0 = time.perf_counter()
    for k in range(n):
        if k % 12 == 0:  # a 10 Hz speed/yaw-rate outer loop, like a controller
            v = state.x[2] * math.cos(state.x[4]) + state.x[3] * math.sin(state.x[4])
            u = np.array([np.clip(3.0 - v, -2, 1.5), np.clip(0.5 * (0.05 * (k > n // 2) - state.x[5]), -0.5, 0.5)])
        state = plant.step(u)
    plant_s = time.perf_counter() - t0
    fdm = plant.fdm
    t0 = time.perf_counter()
    for _ in range(n):
        fdm.run()
    bare_s = time.perf_counter() - t0
    print(
        f"{name:6s} reset {reset_ms:6.1f} ms | bare fdm.run {bare_s / n * 1e6:6.1f} µs/step | "
        f"plant+adapter {plant_s / n * 1e6:6.1f} µs/step | plant-only {SECONDS / plant_s:6.0f}x real time"
    )


if __name__ == "__main__":
    for aircraft in ("c172p", "737"):
        bench(aircraft)
