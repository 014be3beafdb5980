"""One sample on a worker: run it in a forked child of the worker process and hand back its files.

The worker process imports taxitest once (the first job preloads the modules a run needs); each sample
then runs in a fork of it, which starts with all of that already imported and costs a few milliseconds.
The fork is what makes a sample safe to lose: a run that crashes the interpreter (a segfault in a native
library) ends only its child, and a run that hangs is killed at its per-sample timeout. Either way the
sample comes back with its status, its error and whatever it had logged, and the worker goes on.
Without os.fork (not POSIX) the run happens in the worker's thread and the timeout cannot be enforced.
"""

from __future__ import annotations

import importlib
import os
import pickle
import select
import shutil
import signal
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

PRELOAD = (
    "taxitest.experiment",
    "taxitest.scenario.build",
    "taxitest.airport",
    "taxitest.routing",
    "taxitest.reference",
    "taxitest.control.mpc_cbf",
    "taxitest.control.pid_cbf",
    "taxitest.plants.unicycle",
    "cvxpy",
    "clarabel",
)
PRELOAD_JSBSIM = ("taxitest.plants.jsbsim_plant", "taxitest.plants.crosswind", "jsbsim")
PRELOAD_PLOTS = ("taxitest.plotting.run_plots",)
STATUS_HUNG = "hung"  # no result within the per-sample timeout; killed
STATUS_CRASHED = "crashed"  # the run's process died without a result
STATUS_BAD_INPUT = "bad_input"  # the scenario refused the sample when it was built
STATUS_ERROR = "error"  # an exception outside the control loop (inside it, the run's own "error")
STATUS_LOST = "lost"  # the executor lost the sample (its worker died repeatedly)
PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Job:
    name: str  # the sample's name (its folder)
    data: dict  # the resolved scenario
    source: str  # the base scenario file, for messages and file-relative paths
    timeout_s: float  # [s] wall-clock limit for the whole sample
    plots: bool = False


def run_job(job: Job) -> dict:
    """Run one sample; never raises for a failing run. Returns name, status, error, metrics (None when the
    run did not finish), files {name: bytes} of its results folder, wall_s [s] and the worker's pid."""
    preload(job)  # before the clock starts: a worker pays it once, not per sample
    started = time.perf_counter()
    folder = Path(tempfile.mkdtemp(prefix="taxitest-sample-"))
    try:
        outcome = _forked(job, folder) if hasattr(os, "fork") else _execute(job, folder)
        files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and not p.name.startswith(".")}
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    outcome.update(name=job.name, files=files, wall_s=time.perf_counter() - started, worker=os.getpid())
    return outcome


def preload(job: Job) -> None:
    """Import, once per worker process, what a run of this kind needs, so forks start warm."""
    names = PRELOAD
    if job.data.get("plant", {}).get("type") == "jsbsim":
        names += PRELOAD_JSBSIM
    if job.plots:
        names += PRELOAD_PLOTS
    for name in names:
        importlib.import_module(name)


def _execute(job: Job, folder: Path) -> dict:
    from taxitest.errors import InputError
    from taxitest.experiment import run_scenario
    from taxitest.scenario.schema import parse_scenario

    try:
        scenario = parse_scenario(job.data, job.source, base_dir=Path(job.source).parent)
        result = run_scenario(scenario, folder, progress=False, plots=job.plots)
    except InputError as exc:
        return {"status": STATUS_BAD_INPUT, "error": str(exc), "metrics": None}
    except Exception as exc:  # noqa: BLE001 - a failing sample is a result, not the end of the campaign
        (folder / "error.txt").write_text(traceback.format_exc())
        return {"status": STATUS_ERROR, "error": f"{type(exc).__name__}: {exc}", "metrics": None}
    o = result.outcome
    return {"status": o.status, "error": "" if o.status == "reached_goal" else o.reason, "metrics": result.metrics}


def _forked(job: Job, folder: Path) -> dict:
    reader, writer = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: run, send the outcome, leave without running the worker's exit handlers
        code = 1
        try:
            os.close(reader)
            _become_child(parent)
            data = pickle.dumps(_execute(job, folder))
            view = memoryview(data)
            while view:
                view = view[os.write(writer, view) :]
            code = 0
        finally:
            os._exit(code)
    os.close(writer)
    chunks, timed_out = [], False
    deadline = time.monotonic() + job.timeout_s
    try:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([reader], [], [], remaining)
            if ready:
                chunk = os.read(reader, 1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
    finally:
        os.close(reader)
        if timed_out:
            _kill(pid)
        _, status = os.waitpid(pid, 0)
    if timed_out:
        return {
            "status": STATUS_HUNG,
            "error": f"no result within the per-sample timeout of {job.timeout_s:g} s; the run was killed",
            "metrics": None,
        }
    try:
        return pickle.loads(b"".join(chunks))
    except Exception:  # noqa: BLE001 - nothing or half a message: the child died
        return {
            "status": STATUS_CRASHED,
            "error": f"the run's process died without a result ({_death(status)})",
            "metrics": None,
        }


def _become_child(parent: int) -> None:
    """Ctrl-C belongs to the campaign's client; the child dies with the worker that forked it (Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the worker died before prctl took effect
        os._exit(1)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _death(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            return f"signal {signal.Signals(sig).name}"
        except ValueError:
            return f"signal {sig}"
    return f"exit code {os.WEXITSTATUS(status)}" if os.WIFEXITED(status) else f"status {status}"
