"""Benchmark: what MAVLink streaming (default rates, one UDP link + a tlog) adds to a headless run.

The run is the lead's runner (taxitest.runner.Loop) with the unicycle plant at 100 Hz, a cheap pure-pursuit controller at
10 Hz (the worst case: with MPC-CBF at milliseconds per step the share is far smaller) and an
L-shaped reference at KLAF. A UDP socket bound on loopback stands in for the ground station and
drains what arrives. Runs alternate with and without streaming; the median of each is compared.
Target: streaming adds < 5 % wall time. Also reports the raw cost per sink update and message.

    .venv/bin/python benchmarks/bench_mavlink.py [--sim-seconds 120] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taxitest.aircraft import load_aircraft  # noqa: E402
from taxitest.frames import LocalFrame  # noqa: E402
from taxitest.interfaces import ControlInfo, Pose, RunInfo  # noqa: E402
from taxitest.mavlink import make_sinks  # noqa: E402
from taxitest.plants.unicycle import UnicyclePlant  # noqa: E402
from taxitest.reference import build_reference  # noqa: E402
from taxitest.runner import Loop  # noqa: E402
from taxitest.safety_monitor import SafetyMonitor  # noqa: E402

KLAF = (40.412304, -86.936898, 185.9)


class PurePursuit:
    """Speed P-control and heading PD onto a point 8 m ahead on the reference (cheap: ~50 µs)."""

    def __init__(self, reference, dt: float = 0.1):
        self.reference, self.dt = reference, dt

    def make_step(self, t, x):
        ref = self.reference.sample(t + 2.0)
        theta, omega = x[4], x[5]
        speed = x[2] * math.cos(theta) + x[3] * math.sin(theta)
        aim = math.atan2(ref.p[1] - x[1], ref.p[0] - x[0])
        err = math.atan2(math.sin(aim - theta), math.cos(aim - theta))
        u = np.array([np.clip(1.0 * (float(ref.speed) - speed) + 0.9, -3, 1.5), np.clip(2 * err - 2 * omega, -2, 2)])
        return u, ControlInfo(status="ok", solve_ms=0.05)


DRAIN = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
n = 0
s.settimeout(0.5)
while True:
    try:
        s.recv(4096)
        n += 1
    except socket.timeout:
        pass
    except KeyboardInterrupt:
        break
print(n, flush=True)
"""


class Drain:
    """A stand-in ground station in ANOTHER process (a thread here would steal the GIL): binds UDP, counts packets."""

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", DRAIN], stdout=subprocess.PIPE, text=True)
        self.port = int(self.proc.stdout.readline())

    def finish(self) -> int:
        self.proc.send_signal(signal.SIGINT)
        out = self.proc.communicate(timeout=10)[0].split()
        return int(out[-1]) if out else 0


def one_run(sim_seconds: float, sinks) -> float:
    model = load_aircraft("c172p").model
    waypoints = np.array([[0.0, 0.0], [250.0, 0.0], [250.0, 300.0]])
    reference = build_reference(waypoints, turn_radius=12.0, speed=3.0)
    start = Pose(0.0, 0.0, 0.0, 0.0)
    frame = LocalFrame(KLAF[0], KLAF[1])
    runner = Loop(
        plant=UnicyclePlant(model, dt=0.01), controller=PurePursuit(reference), monitor=SafetyMonitor(reference, (), 8.0),
        start=start, duration=sim_seconds, goal=np.array([1e6, 1e6]), goal_tolerance=1.0,
        info=RunInfo("bench", frame, KLAF[2], waypoints, start), sinks=sinks,
    )
    t0 = time.perf_counter()
    runner.run()
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim-seconds", type=float, default=120.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    drain = Drain()
    plain, streamed, sent = [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        one_run(5.0, [])  # warm up imports and caches
        for i in range(args.repeats):
            plain.append(one_run(args.sim_seconds, []))
            sinks = make_sinks([f"udpout:127.0.0.1:{drain.port}"], Path(tmp) / f"run{i}.tlog")
            streamed.append(one_run(args.sim_seconds, sinks))
            sent = sinks[0].sent
    time.sleep(0.3)
    received = drain.finish()
    a, b = statistics.median(plain), statistics.median(streamed)
    overhead = (b - a) / a * 100.0
    steps = args.sim_seconds * 10
    print(f"headless run, {args.sim_seconds:g} s simulated (plant 100 Hz, controller 10 Hz), {args.repeats} repeats")
    print(f"  without streaming: median {a:.3f} s   with MAVLink UDP + tlog: median {b:.3f} s")
    print(f"  messages per run {sent} ({sent / args.sim_seconds:.1f} msg/s of simulated time); "
          f"ground station received {received} packets over all runs")
    print(f"  streaming cost {(b - a) / steps * 1e6:.1f} µs per control step, "
          f"{(b - a) / max(sent, 1) * 1e6:.1f} µs per message")
    print(f"  overhead {overhead:+.2f} % (target < 5 %): {'PASS' if overhead < 5.0 else 'FAIL'}")
    return 0 if overhead < 5.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
