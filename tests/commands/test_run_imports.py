"""Start-up (issue 15): a run imports only what it uses. A unicycle MPC-CBF run without plots or MAVLink,
whose compiled map is in the cache, needs neither cvxpy (nor scipy under it) nor pymavlink, matplotlib,
JSBSim or CasADi; the first run of a problem shape compiles the map and so does import cvxpy."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

LINE = "[[-1122.8, 174.5], [-1024.3, 157.2]]"  # 100 m of runway 10 at KLAF [m]
SCENARIO = (f'name = "imports"\nairport = "KLAF"\nduration = 3.0\n[route]\nline = {LINE}\nspeed = 3.0\n'
            '[output]\nplots = false\n')
HEAVY = ("cvxpy", "scipy", "pymavlink", "matplotlib", "jsbsim", "casadi")
PROBE = """
import json, sys
from taxitest.cli import main
code = main(["run", sys.argv[1], "--out", sys.argv[2], "--quiet", "--no-plots"])
print(json.dumps({"code": code, "heavy": sorted({m.split(".")[0] for m in sys.modules} & set(sys.argv[3:]))}))
"""


def _run(scenario: Path, out: Path, cache: Path) -> dict:
    env = {**os.environ, "TAXITEST_CACHE_DIR": str(cache)}
    proc = subprocess.run([sys.executable, "-c", PROBE, str(scenario), str(out), *HEAVY], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_unicycle_run_with_a_warm_map_cache_imports_no_heavy_optional_package(tmp_path):
    scenario = tmp_path / "imports.toml"
    scenario.write_text(SCENARIO)
    cold = _run(scenario, tmp_path / "cold", tmp_path / "cache")
    assert cold["heavy"] == ["cvxpy", "scipy"]  # the map was compiled (and cached) by cvxpy
    warm = _run(scenario, tmp_path / "warm", tmp_path / "cache")
    assert warm["heavy"] == [] and warm["code"] == cold["code"]
    assert (json.loads((tmp_path / "warm" / "metrics.json").read_text())["control_steps"]
            == json.loads((tmp_path / "cold" / "metrics.json").read_text())["control_steps"])
