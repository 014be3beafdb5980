"""Start-up: CPU time from process start to the first control step of `taxitest run` (issue 15).

Each repeat is a fresh process running the CLI on scenarios/klaf_mpc_none.toml (unicycle MPC-CBF) with
--no-plots and no MAVLink, with warm caches in a private cache folder (a first run fills it: the compiled
MPC map, the airport file's positions, the route); the child notes its own CPU time (user + system of all
its threads, since the process started: interpreter, imports, parser, airport, route, reference,
controller) when the controller is asked for its first step, and stops the run there. Also printed: that
first run's CPU (cold caches: cvxpy compiles the map, networkx plans, pyproj projects), a bare
interpreter's CPU (`python -c pass`) as the floor, and which optional heavy packages, and which of the
packages only a cold cache needs (networkx, pyproj), the warm runs imported. The children write and read
their .pyc files in a private folder (PYTHONPYCACHEPREFIX; PYTHONDONTWRITEBYTECODE is dropped), as an
installed taxitest has them: without them every one of our ~90 modules is compiled from source at every
start (+0.1 s), which --no-pyc shows. Target: <= 0.4 s.

    python benchmarks/bench_startup.py [--repeats 5] [--scenario FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.4
HEAVY = ("cvxpy", "scipy", "pymavlink", "matplotlib", "jsbsim", "casadi")
COLD_ONLY = ("networkx", "pyproj")  # the route and position caches spare a warm run these
CHILD = """
import json, resource, sys, time
wall0 = time.perf_counter()

class FirstStep(BaseException):
    pass

def cpu():
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime

from taxitest.cli import main
import taxitest.control.mpc_cbf as mpc  # the run imports it anyway: importing it first adds no CPU

def first_step(self, t, x):
    raise FirstStep(json.dumps({"cpu": cpu(), "wall": time.perf_counter() - wall0,
                                "heavy": sorted({m.split(".")[0] for m in sys.modules} & set(sys.argv[3:]))}))

mpc.MpcCbf.make_step = first_step
try:
    main(["run", sys.argv[1], "--out", sys.argv[2], "--quiet", "--no-plots"])
except FirstStep as done:
    print(done.args[0])
"""


def child_cpu(args: list[str], env: dict) -> subprocess.CompletedProcess:
    # in ROOT: a child's sys.path starts with its working folder, which must not hold another taxitest
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, timeout=300, cwd=ROOT)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "klaf_mpc_none.toml")
    ap.add_argument("--no-pyc", action="store_true", help="measure without .pyc files (every module compiled)")
    args = ap.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {os.cpu_count()} cores, Python {platform.python_version()}, load average {load:.2f}")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cpu, wall, heavy, cold = [], [], None, None
    with tempfile.TemporaryDirectory() as tmp:
        env["TAXITEST_CACHE_DIR"] = str(Path(tmp) / "cache")
        if args.no_pyc:
            env["PYTHONDONTWRITEBYTECODE"] = "1"
        else:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pyc")
        for i in range(args.repeats + 1):  # the first warms the map cache and the .pyc files
            proc = child_cpu(["-c", CHILD, str(args.scenario), str(Path(tmp) / f"run{i}"), *HEAVY, *COLD_ONLY], env)
            lines = proc.stdout.strip().splitlines()
            if not lines:
                print(f"the child failed: {proc.stderr.strip()}")
                return 2
            got = json.loads(lines[-1])
            if not i:
                cold = got["cpu"]
            else:
                cpu.append(got["cpu"])
                wall.append(got["wall"])
                heavy = got["heavy"]
        bare = []  # in the same .pyc folder (with PYTHONPYCACHEPREFIX the standard library's are there too)
        for _ in range(args.repeats + 1):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            child_cpu(["-c", "pass"], env)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            bare.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        bare = bare[1:]
    med = statistics.median(cpu)
    print(f"{args.scenario.name}, --no-plots, no MAVLink, warm map cache, "
          f"{'no .pyc files' if args.no_pyc else 'warm .pyc files'}; {args.repeats} fresh processes")
    print(f"  CPU to the first control step [s]: {' '.join(f'{c:.3f}' for c in cpu)}; median {med:.3f}")
    print(f"  wall to the first control step (after interpreter start) [s]: median {statistics.median(wall):.3f}")
    print(f"  the first run, cold caches (map compiled, route planned, airport projected): {cold:.3f} s CPU")
    print(f"  a bare interpreter (python -c pass): median {statistics.median(bare):.3f} s CPU")
    print(f"  heavy optional packages imported: {', '.join(sorted(set(heavy) & set(HEAVY))) or 'none'}; "
          f"needed only by a cold cache: {', '.join(sorted(set(heavy) & set(COLD_ONLY))) or 'none'}")
    verdict = "PASS" if med <= TARGET_S else "FAIL"
    print(f"  target <= {TARGET_S} s CPU: {verdict} (median {med:.3f} s; a loaded machine raises it, re-run idle)")
    return 0 if med <= TARGET_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
