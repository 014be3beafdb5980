"""What produced a run's results, beside them: metrics.json's "provenance" and scenario.toml's [provenance].

The scenario alone does not fix a run: the airport and aircraft it names are files found on a search path
(taxitest.resources: the working folder and TAXITEST_PATH come before the bundled ones, so "KLAF" may be another
file), and the code and the numerical packages change results in their last digits. Recorded: the taxitest
version and, when the package is a file tracked in a git checkout, its commit (and whether the checkout had
uncommitted changes); the versions of the packages a run's numbers go through; the airport and aircraft files
read, each with its sha256; the descriptor's values; and what the plant type reports it used
(taxitest.registry.PlantType.provenance: the JSBSim adapter's values and model file).

The schema accepts a [provenance] table in a scenario and ignores it, so a results folder's scenario.toml
reruns as it is; the rerun records its own.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import platform
import subprocess
from functools import cache
from pathlib import Path

import taxitest
from taxitest.versions import package_version

PACKAGES = ("numpy", "scipy", "jsbsim", "cvxpy", "clarabel", "casadi")  # those a run's numbers go through
GIT_TIMEOUT_S = 5.0


def run_provenance(parts, traffic: dict | None = None) -> dict:
    """The provenance of a run from its parts (taxitest.scenario.build.RunParts); None values where a fact is
    unknown (not in a checkout, a package not installed). traffic: the parts of each other aircraft by name (a
    traffic run): under "traffic", each one's descriptor file and JSBSim model file with their sha256 (their
    values follow from those files and the resolved scenario; in full, 16 JSBSim aircraft would not fit the
    16 KiB that a results folder keeps for metrics.json on a full disk)."""
    commit, dirty = git_commit(Path(taxitest.__file__).resolve().parent)
    out = {
        "taxitest": taxitest.__version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "python": platform.python_version(),
        "packages": {name: package_version(name) for name in PACKAGES},
        "airport": {"name": parts.scenario.airport, **file_record(parts.airport.file)},
        **vehicle_provenance(parts),
    }
    if traffic:
        out["traffic"] = {name: _files_of(vehicle_provenance(other)) for name, other in traffic.items()}
    return out


def vehicle_provenance(parts) -> dict:
    """{"aircraft": the descriptor read (file, sha256, values), "plant": what its plant type reports}."""
    from taxitest import registry

    aircraft = parts.aircraft
    out = {"aircraft": {
        "name": aircraft.name, **file_record(aircraft.path), "wingspan_m": aircraft.wingspan_m,
        "jsbsim_model": aircraft.jsbsim_model, "routing": dataclasses.asdict(aircraft.routing),
        "model": dataclasses.asdict(aircraft.model), "jsbsim": dict(aircraft.jsbsim),
    }}
    describe = registry.plant_type(parts.scenario.plant.kind).provenance
    if describe is not None:
        out["plant"] = describe(parts)
    return out


def _files_of(record: dict) -> dict:
    aircraft = record["aircraft"]
    out = {"aircraft": {k: aircraft[k] for k in ("name", "file", "sha256")}}
    if "model_file" in record.get("plant", {}):
        out["jsbsim_model_file"] = record["plant"]["model_file"]
    return out


def file_record(path) -> dict:
    """{"file": the absolute path, "sha256": of its bytes}; None for both when there is no file or it cannot be
    read now (the run read it already; the record says so rather than failing the run)."""
    if path is None:
        return {"file": None, "sha256": None}
    path = Path(path).resolve()
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        digest = None
    return {"file": str(path), "sha256": digest}


@cache
def git_commit(folder: Path) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout that tracks folder/__init__.py; (None, None) when there is none (an
    installed copy, no git, a copy of the tree), never an error. dirty: tracked files differ from the commit.
    Asked once per process: a batch's runs record the commit of the code the process loaded, even when a commit
    is made while it runs."""
    def git(*args) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True,
                                  timeout=GIT_TIMEOUT_S, check=False)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    if git("ls-files", "--error-unmatch", "__init__.py") is None:  # not a tracked file of a checkout
        return None, None
    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = git("status", "--porcelain", "--untracked-files=no")
    return commit, None if status is None else bool(status)


def json_ready(value):
    """A copy for metrics.json (strict JSON: a number that is not finite becomes null)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def without_none(value):
    """A TOML-ready copy (TOML has no null: unknown facts are left out)."""
    if isinstance(value, dict):
        return {k: without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [without_none(v) for v in value]
    return value
