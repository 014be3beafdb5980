"""Runs mutants through taxitest's command line in this process and judges each outcome.

A case fails when: the command raises (a traceback), exits with a code other than 0, 1 or 2, takes
longer than its limit (a hang), exits 0 on a nonsense mutant, prints "Traceback", or exits 2 with an
error of more than one line (argparse's usage line plus its error is the one allowed form; one-line
warnings may precede it).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from taxitest.cli import main

from mutator import Mutant

CASE_LIMIT_S = 60.0  # [s] a case taking longer is a hang (a --check of the slowest scenario takes ~1 s)


class Hang(BaseException):
    """Raised by the alarm when a case runs past its limit."""


@dataclass
class Case:
    mutant: Mutant
    code: int | None
    stdout: str
    stderr: str
    seconds: float
    problem: str | None  # None: the case passed


def run_case(mutant: Mutant, folder: Path, limit_s: float = CASE_LIMIT_S) -> Case:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in mutant.files.items():
        path = folder / name
        if mutant.special == "fifo":
            path.unlink(missing_ok=True)
            os.mkfifo(path)
        else:
            path.write_bytes(data.replace(b"{dir}", str(folder).encode()))
    argv = [a.replace("{dir}", str(folder)) for a in mutant.argv]
    out, err = io.StringIO(), io.StringIO()
    code, problem = None, None

    def alarm(signum, frame):
        raise Hang()

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    start = time.perf_counter()
    cwd = os.getcwd()
    try:
        os.chdir(folder)  # anything a mutant writes by default lands in its own folder
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except Hang:
        problem = f"hang: still running after {limit_s:g} s"
    except BaseException as exc:  # noqa: BLE001 - that is the finding
        problem = f"traceback: {type(exc).__name__}: {str(exc)[:200]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(cwd)
    seconds = time.perf_counter() - start
    stdout, stderr = out.getvalue(), err.getvalue()
    if problem is None:
        problem = judge(mutant, code, stderr)
    if problem is None and mutant.results and code in (0, 1):
        problem = judge_verdict(Path(mutant.results.replace("{dir}", str(folder))), code)
    return Case(mutant, code, stdout, stderr, seconds, problem)


def judge(mutant: Mutant, code, stderr: str) -> str | None:
    if code not in (0, 1, 2):
        return f"exit code {code!r}"
    if "Traceback" in stderr:
        return "a traceback on stderr"
    # one-line warnings (`taxitest: warning: ...`, a choice the user should know about) may come first
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("taxitest: warning: ")]
    if code == 2 and not (len(lines) == 1 or lines and lines[0].startswith("usage:") and "error:" in lines[-1]):
        return f"exit 2 with {len(lines)} lines of error: {stderr[:300]!r}"
    if code == 0 and mutant.nonsense:
        return "exit 0 on nonsense"
    return None


def judge_verdict(out: Path, code: int) -> str | None:
    """A run's exit code must be its metrics' verdict: 0 exactly when it reached the goal safely."""
    try:
        metrics = json.loads((out / "metrics.json").read_text())
    except (OSError, ValueError) as exc:
        return f"exit {code} without a readable metrics.json: {exc}"
    if (code == 0) != (metrics.get("reached_goal") is True and metrics.get("safe") is True):
        return f"exit {code} but metrics say reached_goal={metrics.get('reached_goal')}, safe={metrics.get('safe')}"
    return None


def summary(cases: list[Case]) -> str:
    codes = Counter(c.code for c in cases)
    problems = [c for c in cases if c.problem]
    slowest = max(cases, key=lambda c: c.seconds)
    lines = [f"{len(cases)} cases: " + ", ".join(f"exit {k}: {v}" for k, v in sorted(codes.items(), key=str))
             + f"; {sum(c.mutant.nonsense for c in cases)} nonsense; {len(problems)} problems; "
             f"slowest {slowest.seconds:.2f} s ({slowest.mutant.label[:60]})"]
    lines += [f"  {c.problem}: {c.mutant.label}" for c in problems]
    return "\n".join(lines)
