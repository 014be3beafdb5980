"""Benchmark: what MAVLink streaming (default rates, one UDP link + a tlog) adds to a headless run.

The run is a real scenario end to end (taxitest.experiment.run_scenario): scenarios/klaf_mpc_none.toml
(MPC-CBF on the unicycle, plant 100 Hz, controller 10 Hz) with duration = 60 s, plots and progress
off. A UDP socket in another process stands in for the ground station and drains what arrives.
The sinks are built from the command line `taxitest run --mavlink udpout:... --tlog FILE` gives
(cli_options.sinks_from_args). Runs alternate with and without streaming; the medians of wall time and of
CPU time are compared, the CPU time of a run being its process's own plus that of any child process it
reaped (RUSAGE_CHILDREN; the telemetry works in the run's process, so that is 0 unless a sink forks). The
time spent inside the sink's own calls is also measured directly (a timing wrapper around it, wall and
thread CPU time). Target: streaming adds < 5 % to the total CPU time (run plus any child); wall time is
printed too but swings with the machine's load.

    .venv/bin/python benchmarks/bench_mavlink.py [--scenario FILE] [--duration 60] [--repeats 5]
"""

from __future__ import annotations

import argparse
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taxitest.experiment import run_scenario  # noqa: E402
from taxitest.mavlink.cli_options import add_stream_arguments, sinks_from_args  # noqa: E402
from taxitest.scenario import load_scenario  # noqa: E402

DRAIN = """
import socket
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


class TimedSink:
    """Wraps a sink and adds the wall time of its start/update/close calls to `seconds`."""

    def __init__(self, sink):
        self.sink, self.seconds, self.cpu_seconds, self.updates = sink, 0.0, 0.0, 0

    def _timed(self, fn, *args):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn(*args)
        self.seconds += time.perf_counter() - t0
        self.cpu_seconds += time.thread_time() - c0

    def start(self, info):
        self._timed(self.sink.start, info)

    def update(self, record):
        self.updates += 1
        self._timed(self.sink.update, record)

    def close(self):
        self._timed(self.sink.close)


def count_messages(tlog: Path) -> int:
    from pymavlink import mavutil

    conn, n = mavutil.mavlink_connection(str(tlog)), 0
    while conn.recv_match() is not None:
        n += 1
    return n


def stream_sinks(argv: list[str]) -> list:
    """The sinks `taxitest run` builds for these streaming options."""
    parser = argparse.ArgumentParser()
    add_stream_arguments(parser)
    return sinks_from_args(parser.parse_args(argv))


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def one_run(scenario_path: Path, duration: float, out: Path, sinks) -> tuple[float, float, float]:
    """(wall, this process's CPU, reaped children's CPU) seconds of one run_scenario call."""
    scenario = load_scenario(scenario_path, [f"duration={duration:g}"])
    t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
    run_scenario(scenario, out, sinks=sinks, progress=False, plots=False)
    return time.perf_counter() - t0, time.process_time() - c0, _children_cpu() - k0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "klaf_mpc_none.toml")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    drain = Drain()
    plain, streamed, in_sink, in_sink_cpu, sent = [], [], [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        one_run(args.scenario, 3.0, tmp / "warm", [])  # imports, solver set-up, caches
        for i in range(args.repeats):
            plain.append(one_run(args.scenario, args.duration, tmp / f"plain{i}", []))
            (sink,) = stream_sinks(["--mavlink", f"udpout:127.0.0.1:{drain.port}", "--tlog", str(tmp / f"run{i}.tlog")])
            timed = TimedSink(sink)
            streamed.append(one_run(args.scenario, args.duration, tmp / f"streamed{i}", [timed]))
            in_sink.append(timed.seconds)
            in_sink_cpu.append(timed.cpu_seconds)
            sent, updates = count_messages(tmp / f"run{i}.tlog"), timed.updates
    time.sleep(0.3)
    received = drain.finish()
    med = statistics.median
    a, b = med(r[0] for r in plain), med(r[0] for r in streamed)
    ac, bc = med(r[1] + r[2] for r in plain), med(r[1] + r[2] for r in streamed)
    child = med(r[2] for r in streamed)
    s, sc = med(in_sink), med(in_sink_cpu)
    wall_overhead, cpu_overhead = (b - a) / a * 100.0, (bc - ac) / ac * 100.0
    from bench_closed_loop import machine

    print(f"machine: {machine()}")
    print(f"{args.scenario.name}, duration {args.duration:g} s simulated, plots off; {args.repeats} alternating "
          f"repeats each")
    print(f"  wall [s] without streaming: {' '.join(f'{r[0]:.3f}' for r in plain)}")
    print(f"  wall [s] with UDP + tlog:   {' '.join(f'{r[0]:.3f}' for r in streamed)}")
    print(f"  CPU [s] without streaming:  {' '.join(f'{r[1] + r[2]:.3f}' for r in plain)}")
    print(f"  CPU [s] with (run + children): {' '.join(f'{r[1]:.3f}+{r[2]:.3f}' for r in streamed)}")
    print(f"  median wall without {a:.3f} s, with {b:.3f} s: {wall_overhead:+.2f} % (load-dependent)")
    print(f"  median CPU  without {ac:.3f} s, with {bc:.3f} s (of which child processes {child:.3f} s): "
          f"overhead {cpu_overhead:+.2f} %")
    print(f"  in the loop's calls to the sink: median {s * 1e3:.1f} ms wall = {s / a * 100.0:.2f} % "
          "of the plain run's wall time, "
          f"{sc * 1e3:.1f} ms CPU = {sc / ac * 100.0:.2f} % of its CPU time; "
          f"{s / max(updates, 1) * 1e6:.0f} µs wall per control step, {s / max(sent, 1) * 1e6:.0f} µs per message")
    print(f"  messages per run {sent} over {updates} control steps; the ground station received {received} datagrams "
          f"over all runs")
    verdict = cpu_overhead
    print(f"  target < 5 % added to the total CPU time (run plus any child, medians of the alternating runs): "
          f"{'PASS' if verdict < 5.0 else 'FAIL'} ({verdict:+.2f} %)")
    return 0 if verdict < 5.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
