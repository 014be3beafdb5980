"""Suite-wide set-up: no skips under CI, the hypothesis profiles, and a header line saying where the
shared folder is looked for (tests/prerequisites.py finds what tests need from outside the repository)."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from prerequisites import SHARED_ENV, shared_root, under_ci

pytest_plugins = ["pytester"]

# Modest example counts keep the suite fast; CI's profile is also derandomised (the same examples on
# every run, so a red CI reproduces). HYPOTHESIS_PROFILE picks one by name, e.g. "thorough" to hunt.
settings.register_profile("dev", max_examples=40, deadline=None)
settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True, print_blob=True)
settings.register_profile("thorough", max_examples=1000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if under_ci() else "dev"))


@pytest.fixture(scope="session", autouse=True)
def _map_cache(tmp_path_factory):
    """The suite's compiled MPC maps go to a folder of its own (runs it starts inherit it), not the user's cache."""
    os.environ["TAXITEST_CACHE_DIR"] = str(tmp_path_factory.mktemp("taxitest-cache"))


def pytest_report_header(config):
    root = shared_root()
    state = "present" if root.is_dir() else "ABSENT"
    mode = "CI=true: a skip is a failure" if under_ci() else "missing prerequisites skip"
    return f"taxitest: shared folder {root} ({state}; override with ${SHARED_ENV}); {mode}"


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """Under CI every skip is a failure: a broken install or a missing ../shared must not pass as skips."""
    report = yield
    if report.skipped and not hasattr(report, "wasxfail") and under_ci():
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        reason = reason.removeprefix("Skipped: ")
        report.outcome = "failed"
        report.longrepr = f"skipped under CI (CI=true), where the suite allows no skips: {reason}"
    return report
