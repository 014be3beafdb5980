"""The rules for what tests need from outside the repository: skip on a developer's machine, fail under CI."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from prerequisites import REPOSITORY, SHARED_ENV, program, shared_path, shared_root


@pytest.fixture
def no_shared(monkeypatch, tmp_path):
    monkeypatch.setenv(SHARED_ENV, str(tmp_path / "missing"))


def test_missing_shared_skips_outside_ci_and_fails_under_ci(monkeypatch, no_shared):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="missing"):
        shared_path("data", "airports")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="under CI"):
        shared_path("data", "airports")


def test_shared_is_beside_the_repository_unless_overridden(monkeypatch, tmp_path):
    monkeypatch.delenv(SHARED_ENV, raising=False)
    assert shared_root() == REPOSITORY.parent / "shared"
    (tmp_path / "data").mkdir()
    monkeypatch.setenv(SHARED_ENV, str(tmp_path))
    assert shared_path("data") == (tmp_path / "data").resolve()


def test_programs_are_found_in_the_interpreters_scripts_folder_without_path(monkeypatch):
    monkeypatch.setenv("PATH", "")
    assert program(Path(sys.executable).name).parent == Path(sys.executable).parent
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception):
        program("no-such-program-taxitest")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="not found"):
        program("no-such-program-taxitest")


def test_ci_run_without_shared_fails_loudly(tmp_path):
    # the real-data tests, run as CI runs them but with the shared folder pointed at a missing one
    env = dict(os.environ, CI="true", **{SHARED_ENV: str(tmp_path / "missing")})
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/airport/test_airport_real_data.py"],
        cwd=REPOSITORY, env=env, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 1, run.stdout[-2000:]
    assert "under CI (CI=true) a missing prerequisite is a failure" in run.stdout
    assert "skipped" not in run.stdout.splitlines()[-1]


def test_any_skip_is_a_failure_under_ci(pytester, monkeypatch):
    pytester.makeconftest((REPOSITORY / "tests" / "conftest.py").read_text())
    pytester.makepyfile(
        prerequisites=(REPOSITORY / "tests" / "prerequisites.py").read_text(),
        test_skips="import pytest\n\ndef test_skipped():\n    pytest.skip('a broken install')\n\n"
        "@pytest.mark.xfail(strict=True)\ndef test_expected_failure():\n    assert False\n",
    )
    monkeypatch.delenv("CI", raising=False)
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(skipped=1, xfailed=1)
    monkeypatch.setenv("CI", "true")
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(failed=1, xfailed=1)
    result.stdout.fnmatch_lines(["*skipped under CI (CI=true), where the suite allows no skips: a broken install*"])
