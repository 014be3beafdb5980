"""Benchmark: the HIL server's link-loss failsafe latency and its lockstep round-trip rate, on loopback.

Failsafe latency: a client in ANOTHER process (a thread would share the GIL with the server) sends
HIL_ACTUATOR_CONTROLS at 50 Hz to a free-running server (unicycle at 100 Hz, --timeout 0.5 s), stops,
and times the arrival of the server's CRITICAL "failsafe: link lost" STATUSTEXT against its own last
send. Repeated, optionally with a second process flooding the server with garbage datagrams the whole
time. Target: 0.47-0.51 s (the figure measured before the peer link), flood or not.
Lockstep rate: a client process answers every state at once for 4000 steps (TCP); round trips/s of the
whole server loop (plant step, five state messages, the answer). Target: no slower than the server on
pymavlink's single-client tcpin before the peer link (the same loop measured 1,374/s there and
1,358-2,126/s with the peer link on the same loaded 2-core machine; a bare pymavlink echo loop reaches
4,400-4,900/s, notes/mavlink.md).

    .venv/bin/python benchmarks/bench_hil.py [--repeats 10]
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taxitest.dynamics import ModelParams  # noqa: E402
from taxitest.frames import LocalFrame  # noqa: E402
from taxitest.interfaces import Pose  # noqa: E402
from taxitest.mavlink.channels import ChannelMap  # noqa: E402
from taxitest.mavlink.hil_server import HilServer  # noqa: E402
from taxitest.mavlink.peers import open_peer_link  # noqa: E402
from taxitest.plants.unicycle import UnicyclePlant  # noqa: E402

MODEL = ModelParams(force_min=-3.0, force_max=3.0, torque_min=-2.0, torque_max=2.0)
KLAF = LocalFrame(40.412304, -86.936898)
DT = 0.01  # [s] plant step
TIMEOUT = 0.5  # [s]

CLIENT = r"""
import os, sys, time
sys.path.insert(0, sys.argv[2])
from taxitest.mavlink import link
port = int(sys.argv[1])
ml = link.dialect()
conn = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
controls = [0.2] + [0.0] * 15
last = None
end = time.monotonic() + 0.5
while time.monotonic() < end:
    conn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, controls, 128, 0))
    last = time.monotonic()
    time.sleep(0.02)
deadline = last + 5.0
while time.monotonic() < deadline:
    conn.select(0.005)
    for msg in link.receive(conn, limit=200)[0]:
        if msg.get_type() == "STATUSTEXT" and "link lost" in msg.text:
            print(f"{time.monotonic() - last:.4f}", flush=True)
            raise SystemExit(0)
print("nan", flush=True)
"""

FLOOD = r"""
import os, socket, sys, time
port = int(sys.argv[1])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
rnd = os.urandom(1 << 16)
i = 0
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    n = 1 + rnd[i % len(rnd)] * 2
    s.sendto(b"\xfd" + rnd[i % 60000:i % 60000 + n], ("127.0.0.1", port))
    i += 1
print(i, flush=True)
"""


def server(url: str, duration: float, lockstep: bool, timeout: float = TIMEOUT):
    peer_link = open_peer_link(url, 1, 1)
    s = HilServer(UnicyclePlant(MODEL, dt=DT), peer_link, frame=KLAF, elevation_m=185.9, start=Pose(0, 0, 0.3, 0.0),
                  channels=ChannelMap(MODEL, DT), duration=duration, lockstep=lockstep, timeout=timeout,
                  wait_first=20.0, say=io.StringIO())
    return s, peer_link


def failsafe_latency(flood: bool) -> float:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    s, peer_link = server(f"udpin:127.0.0.1:{port}", 2.0, lockstep=False)
    thread = threading.Thread(target=s.run, daemon=True)
    thread.start()
    flooder = subprocess.Popen([sys.executable, "-c", FLOOD, str(port), "2.5"], stdout=subprocess.PIPE,
                               text=True) if flood else None
    out = subprocess.run([sys.executable, "-c", CLIENT, str(port), str(ROOT)], capture_output=True, text=True,
                         timeout=30).stdout.strip()
    thread.join(10)
    if flooder is not None:
        flooder.communicate(timeout=10)
    peer_link.close()
    return float(out or "nan")


def lockstep_round_trips(steps: int = 4000) -> float:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    s, peer_link = server(f"tcpin:127.0.0.1:{port}", steps * DT, lockstep=True, timeout=5.0)
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("r", s.run()), daemon=True)
    answer = r"""
import sys, time
sys.path.insert(0, sys.argv[2])
from taxitest.mavlink import link
ml = link.dialect()
conn = link.open_link(f"tcp:127.0.0.1:{sys.argv[1]}", 245, 1)
enc = link.encoder(245, 1)
last = -1
while True:
    conn.select(0.5)
    if link.peer_closed(conn):
        break
    done = False
    for m in link.receive(conn, limit=200)[0]:
        if m.get_type() == "HIL_STATE_QUATERNION" and m.time_usec > last:
            last = m.time_usec
            conn.write(ml.MAVLink_hil_actuator_controls_message(m.time_usec, [0.2] + [0.0] * 15, 128, 1).pack(enc))
            enc.seq = (enc.seq + 1) % 256
        elif m.get_type() == "HEARTBEAT" and m.system_status == ml.MAV_STATE_POWEROFF:
            done = True
    if done:
        break
"""
    thread.start()
    client = subprocess.Popen([sys.executable, "-c", answer, str(port), str(ROOT)])
    started = None
    while started is None:  # the clock starts with the first step
        if s.result.records:
            started = time.perf_counter()
        time.sleep(0.0005)
    thread.join(120)
    elapsed = time.perf_counter() - started
    client.wait(30)
    peer_link.close()
    return (len(box["r"].records) - 1) / elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for flood in (False, True):
        latencies = [failsafe_latency(flood) for _ in range(args.repeats)]
        print(f"failsafe latency after the last command{' under a garbage flood' if flood else ''}: "
              f"min {min(latencies):.3f} s, median {statistics.median(latencies):.3f} s, max {max(latencies):.3f} s "
              f"(timeout {TIMEOUT} s, N = {len(latencies)})")
    rates = [lockstep_round_trips() for _ in range(3)]
    print(f"lockstep round trips over TCP: median {statistics.median(rates):,.0f}/s (N = 3)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
