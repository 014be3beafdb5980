"""Benchmark: what the sensor layer and the EKF add to a run's wall time, and what they cost per simulated second.

Real scenarios end to end (taxitest.experiment.run_scenario), plots and progress off: MPC-CBF on the
unicycle (scenarios/klaf_mpc_none.toml, plant 100 Hz) and on the JSBSim c172p
(scenarios/jsbsim/klaf_c172p_mpc_none.toml, plant 120 Hz), each with duration = 60 s, run alternately
with [sensors] type = "perfect" and with realistic noisy sensors (GNSS 0.5 m, 5 Hz, 100 ms; heading, gyro
and wheel speed 10 Hz) and the EKF. The time spent inside the sensing code itself (Perception.observe per
plant step and Perception.measure per control step, wrapped with a timer) is what the step adds: the target
(under 10 %) is judged on it as added to the rest of the run, inside / (run − inside), and on the whole runs'
CPU, each noisy run against the perfect run just before it (median of the ratios): that one also carries what
the step costs the rest of the loop (its caches) and swings more with the machine's speed between minutes.
Both must be under 10 %.

The absolute cost, which does not depend on how fast the rest of the loop is: the calls one noisy run made
to its Perception (every plant state and command, every control step) are recorded and replayed into a
fresh Perception alone, and its process CPU time is given per simulated second (median of the repeats).
The perfect run's own CPU per simulated second is printed beside it.

    .venv/bin/python benchmarks/bench_sensing.py [--duration 60] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_closed_loop import machine  # noqa: E402

from taxitest import perception as perception_module  # noqa: E402
from taxitest.experiment import run_scenario  # noqa: E402
from taxitest.interfaces import PlantState  # noqa: E402
from taxitest.scenario import load_scenario  # noqa: E402

NOISY = ['sensors.type="noisy"', 'sensors.estimator="ekf"', "sensors.gnss_sigma_m=0.5", "sensors.gnss_rate_hz=5.0",
         "sensors.gnss_latency_s=0.1"]
SCENARIOS = (
    ("unicycle", "scenarios/klaf_mpc_none.toml"),
    ("jsbsim c172p", "scenarios/jsbsim/klaf_c172p_mpc_none.toml"),
)


class Timed:
    """Wraps Perception.observe / measure with a wall-clock accumulator."""

    def __init__(self):
        self.total = 0.0
        self._orig = (perception_module.Perception.observe, perception_module.Perception.measure)

    def __enter__(self):
        observe, measure = self._orig
        timer = self

        def timed_observe(self, u, state):
            t0 = time.perf_counter()
            observe(self, u, state)
            timer.total += time.perf_counter() - t0

        def timed_measure(self, t, state):
            t0 = time.perf_counter()
            out = measure(self, t, state)
            timer.total += time.perf_counter() - t0
            return out

        perception_module.Perception.observe = timed_observe
        perception_module.Perception.measure = timed_measure
        return self

    def __exit__(self, *exc):
        perception_module.Perception.observe, perception_module.Perception.measure = self._orig


class Recorded:
    """Records a run's Perception: its construction and every reset / observe / measure call (states copied)."""

    def __init__(self):
        P = perception_module.Perception
        self._orig = (P.__init__, P.reset, P.observe, P.measure)
        self.args: tuple = ()
        self.calls: list[tuple] = []

    def __enter__(self):
        init, reset, observe, measure = self._orig
        rec = self

        def copied(state):
            return PlantState(state.t, state.x.copy())

        def recorded_init(self, *args, **kwargs):
            rec.args = (args, kwargs)
            init(self, *args, **kwargs)

        def recorded_reset(self, state):
            rec.calls.append(("reset", (copied(state),)))
            reset(self, state)

        def recorded_observe(self, u, state):
            rec.calls.append(("observe", (tuple(map(float, u)), copied(state))))
            observe(self, u, state)

        def recorded_measure(self, t, state):
            rec.calls.append(("measure", (t, copied(state))))
            return measure(self, t, state)

        P = perception_module.Perception
        P.__init__, P.reset, P.observe, P.measure = recorded_init, recorded_reset, recorded_observe, recorded_measure
        return self

    def __exit__(self, *exc):
        P = perception_module.Perception
        P.__init__, P.reset, P.observe, P.measure = self._orig

    def replay_cpu(self) -> float:
        """Process CPU [s] of the recorded calls made on a fresh Perception."""
        args, kwargs = self.args
        perception = perception_module.Perception(*args, **kwargs)
        methods = {"reset": perception.reset, "observe": perception.observe, "measure": perception.measure}
        calls = [(methods[name], call_args) for name, call_args in self.calls]
        t0 = time.process_time()
        for method, call_args in calls:
            method(*call_args)
        return time.process_time() - t0


def one_run(path: str, overrides: list[str], out: Path) -> tuple[float, float]:
    """(wall [s], process CPU [s]) of one run."""
    scenario = load_scenario(ROOT / path, overrides)
    cpu = time.process_time()
    result = run_scenario(scenario, out, progress=False, plots=False)
    return result.outcome.wall_s, time.process_time() - cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"bench_sensing: {machine()}")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for label, path in SCENARIOS:
            base = [f"duration={args.duration}"]
            one_run(path, base, Path(tmp) / "warm")  # imports, JSBSim load
            perfect, perfect_cpu, noisy, noisy_cpu, inside = [], [], [], [], []
            for i in range(args.repeats):
                wall, cpu = one_run(path, base, Path(tmp) / f"p{i}")
                perfect.append(wall)
                perfect_cpu.append(cpu)
                with Timed() as timer:
                    wall, cpu = one_run(path, base + NOISY, Path(tmp) / f"n{i}")
                noisy.append(wall)
                noisy_cpu.append(cpu)
                inside.append(timer.total / (wall - timer.total))
            with Recorded() as recorded:
                one_run(path, base + NOISY, Path(tmp) / "recorded")
            replay = statistics.median(recorded.replay_cpu() for _ in range(args.repeats))
            p, n = statistics.median(perfect), statistics.median(noisy)
            pc, nc = statistics.median(perfect_cpu), statistics.median(noisy_cpu)
            paired = statistics.median(c / b - 1.0 for b, c in zip(perfect_cpu, noisy_cpu))  # neighbours in time
            added = statistics.median(inside)
            worst = max(worst, added, paired)
            per_s = 1000.0 / args.duration
            print(f"  {label}: the sensing + EKF step adds {100 * added:.1f} % to the rest of the run (time inside it, "
                  f"median of {args.repeats}, {args.duration:g} s simulated)")
            print(f"    whole runs, perfect -> noisy + EKF: wall {p:.2f} -> {n:.2f} s ({100 * (n / p - 1):+.1f} %), "
                  f"CPU {pc:.2f} -> {nc:.2f} s ({100 * (nc / pc - 1):+.1f} %; run by run {100 * paired:+.1f} %)")
            print(f"    sensing + EKF alone (the run's calls replayed): {replay * per_s:.2f} ms CPU per simulated s; "
                  f"the perfect run: {pc * per_s:.1f} ms CPU per simulated s")
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    ok = worst < 0.10
    print(f"target: the sensing + EKF step adds under 10 % to a run's wall time, by its own time and by the whole "
          f"runs' CPU run by run: {'met' if ok else 'NOT met'} (worst {100 * worst:.1f} %)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
