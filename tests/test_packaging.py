"""From a wheel installed into a fresh virtual environment, run from an empty folder outside the
checkout: `taxitest plan KLAF ...` and `taxitest run COPIED.toml` on the unicycle and on JSBSim.

The wheel is built from a copy of the sources (the checkout stays clean) and installed without its
dependencies; those come from the test's own environment through a .pth file written after the
install (jsbsim by a link, as it looks for its data in the environment's site-packages), so nothing
is downloaded and the installed taxitest, not the checkout, is what runs.
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "LICENSE", "taxitest", "aircraft", "airports")


def _run(argv, cwd, env, timeout=300):
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(bin folder of a fresh venv with the wheel installed, an empty working folder, the environment)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(REPO / name, src / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TAXITEST_PATH", "VIRTUAL_ENV")}
    pip = [sys.executable, "-m", "pip"]
    built = _run([*pip, "wheel", "--no-deps", "--quiet", "-w", str(tmp / "dist"), str(src)], tmp, env)
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (tmp / "dist").glob("taxitest-*.whl")
    venv = tmp / "venv"
    made = _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp, env)
    assert made.returncode == 0, made.stderr
    python = venv / "bin" / "python"
    done = _run([*pip, "--python", str(python), "install", "--no-deps", "--no-index", "--quiet", str(wheel)], tmp, env)
    assert done.returncode == 0, done.stderr[-2000:]
    site = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp, env)
    deps = Path(sysconfig.get_paths()["purelib"])  # this environment's packages: numpy, cvxpy, jsbsim, ...
    target = Path(site.stdout.strip())
    (target / "taxitest_test_deps.pth").write_text(f"{deps}\n")
    # jsbsim finds its own data (engines, aircraft) only inside one of site.getsitepackages(): link it in
    for entry in [deps / "jsbsim", *deps.glob("jsbsim-*.dist-info")]:
        (target / entry.name).symlink_to(entry, target_is_directory=True)
    empty = tmp / "empty"
    empty.mkdir()
    return venv / "bin", empty, env


def test_the_installed_package_is_the_one_that_runs(installed):
    bin_dir, empty, env = installed
    where = _run([str(bin_dir / "python"), "-c", "import taxitest; print(taxitest.__file__)"], empty, env)
    assert where.returncode == 0 and str(bin_dir.parent) in where.stdout and str(REPO) not in where.stdout


def test_plan_klaf_from_an_empty_folder(installed):
    bin_dir, empty, env = installed
    done = _run([str(bin_dir / "taxitest"), "plan", "KLAF", "--from", "Purdue University Hangar 1", "--to", "RWY 28",
                 "--aircraft", "737", "--json"], empty, env)
    assert done.returncode == 0, done.stderr
    route = json.loads(done.stdout)
    assert route["airport"] == "KLAF" and route["names"][0] == "Purdue University Hangar 1"
    assert route["names"][-1] == "RWY 28" and route["turn_radius_m"] == 25.0  # the bundled 737 descriptor


@pytest.mark.jsbsim
@pytest.mark.parametrize("scenario,plant,model", [
    ("scenarios/klaf_mpc_none.toml", "unicycle", "unicycle"),
    ("scenarios/jsbsim/klaf_737_to_stand.toml", "jsbsim", "737"),
])
def test_a_copied_scenario_runs_from_an_empty_folder(installed, scenario, plant, model):
    bin_dir, empty, env = installed
    copied = empty / f"copied_{plant}.toml"
    shutil.copy2(REPO / scenario, copied)
    done = _run([str(bin_dir / "taxitest"), "run", copied.name, "--set", "duration=4.0", "--no-plots",
                 "--out", f"out_{plant}"], empty, env)
    assert done.returncode in (0, 1), done.stderr  # 4 s does not reach the goal: a timeout is a finished run
    assert "Traceback" not in done.stderr
    out = empty / f"out_{plant}"
    metrics = json.loads((out / "metrics.json").read_text())
    assert (metrics["plant"], metrics["aircraft"]) == (plant, model)
    rows = (out / "log.csv").read_text().splitlines()
    times = [float(r.split(",")[0]) for r in rows[1:]]
    assert rows[0].startswith("t,x,y,") and len(times) >= 30 and times[-1] >= 3.5
