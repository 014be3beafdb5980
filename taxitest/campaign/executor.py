"""Samples on Dask distributed: a LocalCluster of worker processes on this machine, or a running scheduler.

Each worker runs one sample at a time (one thread per worker process; the run itself is single-threaded
Python). Results come back as each sample ends, in the order they end. A worker that dies takes its
sample with it; Dask then reruns it elsewhere, and a sample that keeps killing workers comes back as
"lost" with Dask's error instead of stopping the campaign.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import uuid
from typing import Iterator, Sequence

from taxitest.campaign.worker import STATUS_LOST, Job, run_job
from taxitest.errors import InputError

CONNECT_TIMEOUT_S = 10.0  # [s] to reach a scheduler
WORKER_WAIT_S = 120.0  # [s] for the first worker to join a scheduler that has none


def default_workers() -> int:
    """One worker process per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


class Executor:
    """Use as a context manager: with Executor(workers=2) as ex: for job, result in ex.run(jobs): ..."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        if workers is not None and workers < 1:
            raise InputError(f"--workers {workers}: expected at least 1")
        self.workers = workers
        self.scheduler = scheduler
        self.client = None
        self.cluster = None

    def __enter__(self) -> "Executor":
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(
                    f"--scheduler {self.scheduler}: cannot connect ({exc}); expected the address of a "
                    f"running Dask scheduler, e.g. tcp://127.0.0.1:8786"
                ) from None
            try:
                self.client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                self.close()
                raise InputError(
                    f"--scheduler {self.scheduler}: no worker joined within {WORKER_WAIT_S:g} s; "
                    f"expected `dask worker {self.scheduler}` running somewhere"
                ) from None
        else:
            n = self.workers or default_workers()
            # Ctrl-C belongs to this process, which then closes the cluster: its worker processes start with
            # SIGINT ignored (inherited), so they do not each die with a traceback of their own.
            main = threading.current_thread() is threading.main_thread()
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
            try:
                self.cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.ERROR,
                )
            finally:
                if main:
                    signal.signal(signal.SIGINT, previous)
            self.client = Client(self.cluster)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {})) if self.client is not None else 0
        where = f"scheduler {self.scheduler}" if self.scheduler else "a LocalCluster"
        return f"Dask, {where} with {n} worker process{'es' if n != 1 else ''}"

    def run(self, jobs: Sequence[Job]) -> Iterator[tuple[Job, dict]]:
        """Yield (job, result of run_job) as each job ends. Closing the iterator early cancels the rest."""
        from distributed import as_completed

        if not jobs:
            return
        token = uuid.uuid4().hex[:8]
        keys = [f"taxitest-sample-{job.name}-{token}" for job in jobs]
        by_key = dict(zip(keys, jobs))
        futures = self.client.map(run_job, list(jobs), key=keys, pure=False)
        try:
            for future in as_completed(futures):
                job = by_key[future.key]
                try:
                    result = future.result()
                except Exception as exc:  # noqa: BLE001 - the executor's failure is this sample's result
                    result = {
                        "name": job.name,
                        "status": STATUS_LOST,
                        "error": f"{type(exc).__name__}: {exc}",
                        "metrics": None,
                        "files": {},
                        "wall_s": None,
                        "worker": None,
                    }
                future.release()
                yield job, result
        finally:
            pending = [f for f in futures if not f.done()]
            if pending and self.client is not None:
                self.client.cancel(pending)
