"""Ctrl-C and SIGTERM end a run the same way: the loop stops, the log and metrics are kept, exit 1.

SIGTERM is raised in the main thread as Terminated, a KeyboardInterrupt, so every place that keeps
its work on Ctrl-C keeps it on SIGTERM too. deferred() holds both signals back while a run's verdict
is being written, so metrics.json is never missing for a run that has a log.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C."""

    def __init__(self, message: str = "terminated (SIGTERM)"):
        super().__init__(message)


def _raise_terminated(signum, frame):
    raise Terminated()


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def terminate_like_interrupt():
    """While the block runs, SIGTERM raises Terminated (only in the main thread; elsewhere nothing changes)."""
    if not _main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def deferred():
    """Ctrl-C and SIGTERM that arrive in the block are raised when it ends, not in the middle of it."""
    if not _main_thread():
        yield
        return
    caught: list[int] = []
    handler = lambda signum, frame: caught.append(signum)  # noqa: E731
    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
    if caught:
        raise Terminated() if caught[0] == signal.SIGTERM else KeyboardInterrupt()
