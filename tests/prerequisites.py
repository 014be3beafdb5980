"""What a test needs from outside the repository, found in one place.

A missing prerequisite skips the test on a developer's machine and fails it under CI (CI=true), so a
broken install or a missing ../shared cannot turn CI green by skipping. Hard dependencies (jsbsim,
pymavlink, cvxpy, clarabel, ...) are imported plainly: their absence is always a failure.

TAXITEST_SHARED overrides where ../shared is looked for (e.g. a missing folder, to check the CI rule).
"""

from __future__ import annotations

import os
import shutil
import sys
import sysconfig
from pathlib import Path
from typing import NoReturn

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]
SHARED_ENV = "TAXITEST_SHARED"


def under_ci() -> bool:
    """True when the CI variable says so (CI=true, as CI services set it; also 1 or yes)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def missing(what: str) -> NoReturn:
    """Skip the calling test for a missing prerequisite; under CI fail it instead (never returns)."""
    if under_ci():
        pytest.fail(f"{what}; under CI (CI=true) a missing prerequisite is a failure", pytrace=False)
    pytest.skip(what)


def shared_root() -> Path:
    """Where the shared folder is looked for: $TAXITEST_SHARED, else ../shared beside the repository."""
    override = os.environ.get(SHARED_ENV)
    return Path(override) if override else REPOSITORY.parent / "shared"


def shared_path(*parts: str) -> Path:
    """A folder or file under the shared folder; skips (fails under CI) when it is absent."""
    path = shared_root().joinpath(*parts)
    if not path.exists():
        missing(f"no {path} (the shared folder beside the repository, or ${SHARED_ENV})")
    return path.resolve()


def program(name: str) -> Path:
    """An executable on PATH or in the running interpreter's scripts folder (a venv's bin/, even when
    the venv is not activated); skips (fails under CI) when it is nowhere."""
    scripts = [sysconfig.get_path("scripts"), str(Path(sys.executable).parent)]
    found = shutil.which(name) or shutil.which(name, path=os.pathsep.join(scripts))
    if found is None:
        missing(f"program {name!r} not found on PATH nor in {scripts[0]}")
    return Path(found)
