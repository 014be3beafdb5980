"""Benchmark: what the sensor layer and the EKF add to a run's wall time, and what they cost per simulated second.

Real scenarios, plots and progress off: MPC-CBF on the unicycle (scenarios/klaf_mpc_none.toml, plant 100 Hz)
and on the JSBSim c172p (scenarios/jsbsim/klaf_c172p_mpc_none.toml, plant 120 Hz), each with duration = 60 s,
with [sensors] type = "perfect" and with realistic noisy sensors (GNSS 0.5 m, 5 Hz, 100 ms; heading, gyro and
wheel speed 10 Hz) and the EKF. OpenBLAS runs one thread, as taxitest's command line sets it.

The target (under 10 %) is judged two ways, both must hold:
- paired wall time: the perfect run and the noisy run are built side by side in one process (the runner's
  Stack, with the log written) and stepped in turn, one control interval each, so that both meet the same
  machine speed (this machine's speed swings by tens of % between seconds; two runs a second apart do
  not compare to 1 %); the noisy run's wall time per plant step against the perfect run's. The run built
  (and stepped) first alternates between pairs, and the figure is the mean of the two orders' medians: of two
  identical JSBSim c172p runs, the one built second steps about 0.8 % faster;
- the step's own time: in other pairs, Perception.observe (per plant step) and Perception.measure (per
  control step) wrapped with a timer, as added to the rest of the noisy run, inside / (run - inside).

The absolute cost, which does not depend on how fast the rest of the loop is: the calls one noisy run made
to its Perception (every plant state and command, every control step) are recorded and replayed into a
fresh Perception alone, and its process CPU time is given per simulated second (median of the repeats).
The perfect run's own wall time per simulated second (in the pairs) is printed beside it.

    .venv/bin/python benchmarks/bench_sensing.py [--duration 60] [--repeats 6]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads OpenBLAS, as taxitest.cli sets it
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
from bench_closed_loop import machine  # noqa: E402

from taxitest import perception as perception_module  # noqa: E402
from taxitest.experiment import run_scenario  # noqa: E402
from taxitest.interfaces import PlantState  # noqa: E402
from taxitest.recorder import CsvRecorder  # noqa: E402
from taxitest.runner import Stack  # noqa: E402
from taxitest.scenario import load_scenario  # noqa: E402
from taxitest.scenario.build import build_controller, build_parts, build_plant, build_sensing  # noqa: E402

NOISY = ['sensors.type="noisy"', 'sensors.estimator="ekf"', "sensors.gnss_sigma_m=0.5", "sensors.gnss_rate_hz=5.0",
         "sensors.gnss_latency_s=0.1"]
SCENARIOS = (
    ("unicycle", "scenarios/klaf_mpc_none.toml"),
    ("jsbsim c172p", "scenarios/jsbsim/klaf_c172p_mpc_none.toml"),
)


class Timed:
    """Wraps Perception.observe / measure with a wall-clock accumulator."""

    def __init__(self):
        self.total = 0.0  # [s] inside the wrapped calls
        self.per_step = 0.0  # [s] of that per plant step of the noisy run (set by paired())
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
            rec.calls.append(("observe", (np.array(u, dtype=float), copied(state))))  # an array, as the runner sends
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


def one_run(path: str, overrides: list[str], out: Path) -> None:
    """One whole run, as `taxitest run` makes it."""
    run_scenario(load_scenario(ROOT / path, overrides), out, progress=False, plots=False)


def _stack(path: str, overrides: list[str], out: Path):
    """A run's Stack as the runner builds it (taxitest.runner.Loop), logging to out/log.csv; (stack, closers)."""
    scenario = load_scenario(ROOT / path, overrides)
    parts = build_parts(scenario)
    plant, measure = build_sensing(parts, build_plant(parts))
    out.mkdir(parents=True, exist_ok=True)
    recorder = CsvRecorder(out / "log.csv")
    stack = Stack(
        plant=plant, controller=build_controller(parts), monitor=parts.monitor, start=parts.start, goal=parts.goal,
        goal_tolerance=scenario.goal_tolerance, n_steps=int(math.ceil(parts.duration / plant.dt - 1e-9)),
        info=parts.info, earliest_goal_time=0.5 * parts.reference.duration, measure=measure, on_step=recorder,
        duration=parts.duration,
    )
    return stack, (recorder.close, plant.close)


def paired(path: str, base: list[str], out: Path, noisy_first: bool, timer: Timed | None = None):
    """(perfect, noisy) wall time [s] per plant step and the plant's step [s], the two runs stepped in turn one control
    interval each. The run built first is stepped first: noisy_first swaps both (of two identical JSBSim runs,
    the one built second steps about 0.8 % faster)."""
    runs = [("perfect", base), ("noisy", base + NOISY)]
    if noisy_first:
        runs.reverse()
    built = {name: _stack(path, overrides, out / name) for name, overrides in runs}  # in this order
    wall, steps, running = dict.fromkeys(built, 0.0), dict.fromkeys(built, 0), dict.fromkeys(built, True)
    for stack, _ in built.values():
        if stack.begin() is not None:
            raise RuntimeError(f"{path}: the run did not start")
    clock = time.perf_counter
    while any(running.values()):
        for name, (stack, _) in built.items():
            if not running[name]:
                continue
            t0 = clock()
            while True:  # to the next control step
                steps[name] += 1
                if stack.advance() is not None:
                    running[name] = False
                    break
                if stack.control_due():
                    break
            wall[name] += clock() - t0
    for _, closers in built.values():
        for close in closers:
            close()
    if timer is not None:
        timer.per_step = timer.total / steps["noisy"]
    return wall["perfect"] / steps["perfect"], wall["noisy"] / steps["noisy"], built["perfect"][0].plant.dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=6, help="pairs of each kind (even: either run built first as often)")
    args = ap.parse_args()
    print(f"bench_sensing: {machine()}")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for label, path in SCENARIOS:
            base = [f"duration={args.duration}"]
            one_run(path, base + NOISY, Path(tmp) / "warm")  # imports, JSBSim load
            ratios, inside, perfect = ([], []), [], []  # ratios: (perfect built first, noisy built first)
            for i in range(args.repeats):
                p, n, dt = paired(path, base, Path(tmp) / f"pair{i}", noisy_first=i % 2 == 1)
                ratios[i % 2].append(n / p - 1.0)
                perfect.append(p)
                with Timed() as timer:  # before the runs are built: measure is bound then
                    p, n, _ = paired(path, base, Path(tmp) / f"timed{i}", noisy_first=i % 2 == 0, timer=timer)
                inside.append(timer.per_step / (n - timer.per_step))
            with Recorded() as recorded:
                one_run(path, base + NOISY, Path(tmp) / "recorded")
            replay = statistics.median(recorded.replay_cpu() for _ in range(args.repeats))
            added = statistics.median(inside)
            whole = statistics.mean(statistics.median(r) for r in ratios)  # the build order's bias cancels
            worst = max(worst, added, whole)
            per_s = 1000.0 / args.duration
            print(f"  {label}: the noisy run + EKF takes {100 * whole:+.1f} % wall time per plant step against the "
                  f"perfect run stepped beside it (the mean of the medians with either built first: "
                  f"{', '.join(f'{100 * r:+.1f}' for r in ratios[0])} % perfect first; "
                  f"{', '.join(f'{100 * r:+.1f}' for r in ratios[1])} % noisy first)")
            print(f"    the sensing + EKF step's own time adds {100 * added:.1f} % to the rest of the run (median of "
                  f"{args.repeats}; {', '.join(f'{100 * r:.1f}' for r in inside)} %)")
            print(f"    sensing + EKF alone (the run's calls replayed): {replay * per_s:.2f} ms CPU per simulated s; "
                  f"the perfect run: {statistics.median(perfect) / dt * 1000:.1f} ms wall per simulated s")
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    ok = worst < 0.10
    print(f"target: the sensing + EKF step adds under 10 % to a run's wall time, paired and by its own time: "
          f"{'met' if ok else 'NOT met'} (worst {100 * worst:.2f} %)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
