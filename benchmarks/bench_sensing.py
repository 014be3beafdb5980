"""Benchmark: what the sensor layer and the EKF add to a run's wall time.

Real scenarios end to end (taxitest.experiment.run_scenario), plots and progress off: MPC-CBF on the
unicycle (scenarios/klaf_mpc_none.toml, plant 100 Hz) and on the JSBSim c172p
(scenarios/jsbsim/klaf_c172p_mpc_none.toml, plant 120 Hz), each with duration = 60 s, run alternately
with [sensors] type = "perfect" and with realistic noisy sensors (GNSS 0.5 m, 5 Hz, 100 ms; heading 10 Hz;
gyro 20 Hz; wheel speed 10 Hz) and the EKF. Medians of wall time are compared. Because the machine may
be shared, the time spent inside the sensing code itself (Perception.observe per plant step and
Perception.measure per control step, wrapped with a timer) is also reported as a share of the run's wall
time; other processes disturb it far less than whole-run differences. Target: sensing + EKF < 10 %.

    .venv/bin/python benchmarks/bench_sensing.py [--duration 60] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taxitest import perception as perception_module  # noqa: E402
from taxitest.experiment import run_scenario  # noqa: E402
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


def one_run(path: str, overrides: list[str], out: Path) -> float:
    scenario = load_scenario(ROOT / path, overrides)
    result = run_scenario(scenario, out, progress=False, plots=False)
    return result.outcome.wall_s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"bench_sensing: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for label, path in SCENARIOS:
            base = [f"duration={args.duration}"]
            one_run(path, base, Path(tmp) / "warm")  # imports, JSBSim load
            perfect, noisy, inside = [], [], []
            for i in range(args.repeats):
                perfect.append(one_run(path, base, Path(tmp) / f"p{i}"))
                with Timed() as timer:
                    wall = one_run(path, base + NOISY, Path(tmp) / f"n{i}")
                noisy.append(wall)
                inside.append(timer.total / wall)
            p, n = statistics.median(perfect), statistics.median(noisy)
            share = statistics.median(inside)
            added = n / p - 1.0
            worst = max(worst, share)
            print(f"  {label}: perfect {p:.2f} s, noisy + EKF {n:.2f} s (median of {args.repeats}, {args.duration:g} s "
                  f"simulated): +{100 * added:.1f} % wall; time inside sensing + EKF {100 * share:.1f} % of the run")
    ok = worst < 0.10
    print(
        f"target: sensing + EKF < 10 % of a run's wall time: {'met' if ok else 'NOT met'} (worst {100 * worst:.1f} %)"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
