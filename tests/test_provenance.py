"""A run's results say what produced them: versions, commit, the airport and aircraft files read (with their
sha256, since a name is found on a search path) and the plant's own values."""

import hashlib
import json
import shutil
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

import numpy as np

import taxitest
from taxitest.experiment import run_scenario
from taxitest.provenance import git_commit, run_provenance
from taxitest.resources import bundled_folder
from taxitest.scenario.build import build_parts
from taxitest.scenario.schema import load_scenario, parse_scenario

REPO = Path(__file__).resolve().parents[1]
SHORT = ['route.to="HS 05/23 A#24"', "output.plots=false"]  # Hangar 1 to its first hold-short, 219 m


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True)


def _is_this_checkouts_commit(commit) -> bool:
    """None outside a checkout; in one, HEAD or (when a commit was made since this process first asked) one of
    its ancestors: the commit of the code this process loaded."""
    if _git("ls-files", "--error-unmatch", "taxitest/__init__.py").returncode != 0:
        return commit is None
    return (isinstance(commit, str) and len(commit) == 40
            and _git("merge-base", "--is-ancestor", commit, "HEAD").returncode == 0)


def test_metrics_and_the_resolved_scenario_record_what_produced_the_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the bundled KLAF, not one in the working folder
    s = load_scenario(REPO / "scenarios" / "klaf_mpc_none.toml", SHORT)
    run_scenario(s, tmp_path / "out", progress=False)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    written = tomllib.loads((tmp_path / "out" / "scenario.toml").read_text())
    p = metrics["provenance"]
    assert p["taxitest"] == taxitest.__version__ and _is_this_checkouts_commit(p["git_commit"])
    assert p["packages"]["numpy"] == np.__version__ and p["packages"]["jsbsim"] == metadata.version("jsbsim")
    assert p["packages"]["cvxpy"] == metadata.version("cvxpy")
    assert p["packages"]["clarabel"] == metadata.version("clarabel")
    klaf = bundled_folder("airports") / "KLAF.geojson"
    assert p["airport"] == {"name": "KLAF", "file": str(klaf.resolve()), "sha256": _sha(klaf)}
    unicycle = bundled_folder("aircraft") / "unicycle.toml"
    assert p["aircraft"]["file"] == str(unicycle.resolve()) and p["aircraft"]["sha256"] == _sha(unicycle)
    assert p["aircraft"]["model"]["friction"] == 0.3 and "plant" not in p  # the unicycle plant has no values of its own
    expected = {k: v for k, v in p.items() if v is not None}  # TOML has no null: unknown facts are left out
    assert {k: written["provenance"][k] for k in ("taxitest", "packages", "airport")} == {
        k: expected[k] for k in ("taxitest", "packages", "airport")}
    assert written["provenance"].get("git_commit") == p["git_commit"]
    again = parse_scenario(written, "scenario.toml")  # the results folder's scenario reruns as it is
    assert again.resolved == s.resolved and "provenance" not in again.resolved


def test_an_airport_found_first_on_taxitest_path_is_the_file_recorded(tmp_path, monkeypatch):
    shadow = tmp_path / "mine"
    shadow.mkdir()
    shutil.copyfile(bundled_folder("airports") / "KLAF.geojson", shadow / "KLAF.geojson")
    with open(shadow / "KLAF.geojson", "a") as f:
        f.write("\n")  # another file of the same name: another hash
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TAXITEST_PATH", str(shadow))
    p = run_provenance(build_parts(load_scenario(REPO / "scenarios" / "klaf_mpc_none.toml", SHORT)))
    assert p["airport"]["file"] == str((shadow / "KLAF.geojson").resolve())
    assert p["airport"]["sha256"] == _sha(shadow / "KLAF.geojson") != _sha(bundled_folder("airports") / "KLAF.geojson")


def test_outside_a_checkout_there_is_no_commit_and_no_failure(tmp_path):
    (tmp_path / "__init__.py").write_text("")
    assert git_commit(tmp_path) == (None, None)


def test_the_jsbsim_plant_records_its_descriptor_and_adapter_values_and_model_file():
    s = load_scenario(REPO / "scenarios" / "jsbsim" / "klaf_c172p_mpc_none.toml", SHORT)
    parts = build_parts(s)
    p = run_provenance(parts)["plant"]
    descriptor = tomllib.loads((bundled_folder("aircraft") / "c172p.toml").read_text())["jsbsim"]
    assert p["adapter"]["wheelbase"] == descriptor["wheelbase_m"]
    assert list(p["adapter"]["thrust_accel"]["ys"]) == descriptor["thrust_accel"]
    assert p["adapter"]["stop_speed"] == 0.2  # a default the descriptor does not give
    assert p["jsbsim_config"]["start_hold_s"] == descriptor.get("start_hold_s", 6.0)
    model = Path(p["model_file"]["file"])
    assert model.name == "c172p.xml" and p["model_file"]["sha256"] == _sha(model)
