"""taxitest.cli's process set-up: one OpenBLAS thread unless the user sets OPENBLAS_NUM_THREADS (its idle worker
otherwise spins ~0.1 s of CPU at a run's start, issue 15), in place before numpy loads the library."""

from __future__ import annotations

import os
import subprocess
import sys

PROBE = ("import os, sys; import taxitest.cli; assert 'numpy' not in sys.modules; "
         "print(os.environ['OPENBLAS_NUM_THREADS'])")


def _threads(env: dict) -> str:
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_the_cli_asks_for_one_blas_thread_before_numpy_loads():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _threads(env) == "1"


def test_a_users_blas_thread_count_is_kept():
    assert _threads({**os.environ, "OPENBLAS_NUM_THREADS": "2"}) == "2"
