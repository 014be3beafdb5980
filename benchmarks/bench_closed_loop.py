"""Closed-loop real-time factors next to the floors measured in the same run (issue 15).

Each scenario runs end to end through taxitest.experiment.run_scenario (log.csv written, plots off).
Printed per scenario: simulated time; wall and loop CPU time; the real-time factor (simulated / elapsed)
on wall time and on CPU time; the two floors measured in this process on this machine: Clarabel's bare
re-solve of the QPs the run solved (every SAMPLE_EVERY-th QP of the run is solved again REPEATS times
with nothing updated, ClarabelQP.resolve) times the run's number of QPs, and JSBSim's bare fdm.run
(FDM_STEPS steps of the run's own FGFDMExec after its last step) times the run's plant steps; the
ceiling (simulated / floors: the factor if only the floors cost) and the loop's share of it (CPU RTF /
ceiling). Target: >= 60 % of the ceiling for klaf_mpc_none, klaf_mpc_crosswind_obstacles and the JSBSim
c172p none and crosswind + obstacles. CPU time is what the loop costs this process; wall time swings with
the machine's load. Also: control steps whose plan needed CBF slack.

    python benchmarks/bench_closed_loop.py [SCENARIO ...]
"""

from __future__ import annotations

import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [
    "scenarios/klaf_mpc_none.toml",
    "scenarios/klaf_mpc_crosswind_obstacles.toml",
    "scenarios/klaf_pid_none.toml",
    "scenarios/jsbsim/klaf_c172p_mpc_none.toml",
    "scenarios/jsbsim/klaf_c172p_mpc_crosswind_obstacles.toml",
]
TARGETED = ("klaf_mpc_none", "klaf_mpc_crosswind_obstacles", "klaf_c172p_mpc_none",
            "klaf_c172p_mpc_crosswind_obstacles")
TARGET = 0.60  # loop CPU RTF / ceiling
SAMPLE_EVERY = 10  # every 10th QP of the run is re-solved for the floor
REPEATS = 5  # bare re-solves per sampled QP
FDM_STEPS = 1200  # bare fdm.run calls after the run (10 s at 120 Hz)


def machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}, load average {load:.2f}"


class LoopClock:
    """A sink: the loop's wall and process CPU time (from its start to the close of its sinks)."""

    def start(self, info):
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()

    def update(self, record):
        pass

    def close(self):
        self.wall, self.cpu = time.perf_counter() - self.wall0, time.process_time() - self.cpu0


class Floors:
    """Wraps what the run builds so that its QPs are sampled and its FGFDMExec is timed bare before it closes."""

    def __init__(self):
        self.thetas: list = []
        self.qps = 0
        self.qp = None
        self.plant_steps = 0
        self.fdm_s_per_step = 0.0
        self.slack_steps = 0

    def controller(self, build):
        def wrapped(parts):
            controller = build(parts)
            inner = getattr(controller, "controller", controller)  # a pushback hand-over holds the MPC
            qp = getattr(inner, "_qp", None)
            if qp is not None:
                self.qp = qp
                self.bare_solve = solve = qp.solve  # the floor loads its samples through this, uncounted

                def sampled():
                    if self.qps % SAMPLE_EVERY == 0:
                        self.thetas.append(qp.theta.copy())
                    self.qps += 1
                    return solve()

                qp.solve = sampled
            step = controller.make_step

            def counted(t, x):
                u, info = step(t, x)
                self.slack_steps += info.slack > 1e-6
                return u, info

            controller.make_step = counted
            return controller

        return wrapped

    def plant(self, build):
        def wrapped(parts):
            plant = build(parts)
            step, close = plant.step, plant.close

            def counted(u):
                self.plant_steps += 1
                return step(u)

            def timed_close():
                fdm = getattr(plant, "fdm", None)
                if fdm is not None and hasattr(fdm, "run"):
                    c0 = time.process_time()
                    for _ in range(FDM_STEPS):
                        fdm.run()
                    self.fdm_s_per_step = (time.process_time() - c0) / FDM_STEPS
                close()

            plant.step, plant.close = counted, timed_close
            return plant

        return wrapped

    def solve_s_per_qp(self) -> float:
        """Clarabel's bare solve [s] of the sampled QPs (each loaded, then re-solved REPEATS times), mean."""
        if self.qp is None or not self.thetas:
            return 0.0
        total = 0.0
        for theta in self.thetas:
            self.qp.theta[:] = theta
            self.bare_solve()  # loads the data (a partial update, as in the run)
            c0 = time.process_time()
            for _ in range(REPEATS):
                self.qp.resolve()
            total += (time.process_time() - c0) / REPEATS
        return total / len(self.thetas)


def bench(path: Path, tmp: Path) -> dict:
    from taxitest import experiment
    from taxitest.scenario import load_scenario

    scenario = load_scenario(path)
    floors, clock = Floors(), LoopClock()
    real_controller, real_plant = experiment.build_controller, experiment.build_plant
    experiment.build_controller, experiment.build_plant = floors.controller(real_controller), floors.plant(real_plant)
    try:
        result = experiment.run_scenario(scenario, tmp / scenario.name, sinks=[clock], progress=False, plots=False)
    finally:
        experiment.build_controller, experiment.build_plant = real_controller, real_plant
    sim = result.outcome.stopped_at
    floor_s = floors.qps * floors.solve_s_per_qp() + floors.plant_steps * floors.fdm_s_per_step
    return {
        "name": scenario.name, "status": result.outcome.status, "sim": sim, "wall": clock.wall, "cpu": clock.cpu,
        "rtf_wall": sim / clock.wall, "rtf_cpu": sim / clock.cpu, "ceiling": sim / floor_s if floor_s else math.inf,
        "share": floor_s / clock.cpu, "qps": floors.qps, "solve_ms": 1e3 * floors.solve_s_per_qp(),
        "fdm_us": 1e6 * floors.fdm_s_per_step, "steps": result.metrics["control_steps"], "slack": floors.slack_steps,
    }


def main(paths: list[str]) -> int:
    sys.path.insert(0, str(ROOT))
    print(f"machine: {machine()}")
    print("CPU figures are this process's; the floors are measured in the same run. A loaded machine lowers all "
          "of them: re-run idle for the README.")
    head = (f"{'scenario':36s} {'status':12s} {'sim s':>6s} {'wall s':>6s} {'cpu s':>6s} {'RTF wall':>8s} "
            f"{'RTF cpu':>7s} {'ceiling':>7s} {'share':>6s} {'QPs':>5s} {'solve':>8s} {'fdm.run':>8s} {'slack':>9s}")
    print(head)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            r = bench(ROOT / path, Path(tmp))
            mark = ""
            if r["name"] in TARGETED:
                ok = r["share"] >= TARGET
                failed += not ok
                mark = "  PASS" if ok else "  FAIL"
            floors = math.isfinite(r["ceiling"])  # none measured: no QP and no JSBSim (PID-CBF on the unicycle)
            ceiling = f"{r['ceiling']:6.1f}x" if floors else f"{'n/a':>7s}"
            share = f"{100 * r['share']:5.1f}%" if floors else f"{'n/a':>6s}"
            print(f"{r['name']:36s} {r['status']:12s} {r['sim']:6.1f} {r['wall']:6.2f} {r['cpu']:6.2f} "
                  f"{r['rtf_wall']:7.1f}x {r['rtf_cpu']:6.1f}x {ceiling} {share} "
                  f"{r['qps']:5d} {r['solve_ms']:6.3f}ms {r['fdm_us']:6.2f}µs {r['slack']:4d}/{r['steps']:<4d}{mark}")
    print(f"share = loop CPU RTF / ceiling (floors: bare Clarabel solve x QPs + bare fdm.run x plant steps); "
          f"target >= {100 * TARGET:.0f} % for {', '.join(TARGETED)}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:] or DEFAULT))
