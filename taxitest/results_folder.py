"""Results folders that belong to one run at a time, and folder names made from scenario names.

A run claims its folder with an exclusive lock (flock on .taxitest.lock inside it) for as long as it
writes there; a second run into the same folder fails at once with one line (exit 2) instead of
overwriting the first one's log. The run also sets aside RESERVE_BYTES of disk (.taxitest.reserve)
and frees them just before it writes its verdict: when the log fills the disk, metrics.json still fits.
The operating system drops the lock when the process ends, however it ends (kill -9 included), so a
stale lock never blocks a later run. The lock file stays behind; it is empty but for the pid of the
last run (a run killed outright also leaves its reserve, which the next run takes over).

Default folders come from the scenario's `name`, made safe as a single path component under results/:
a name cannot point anywhere else ("/", "../x" and absolute names included).
"""

from __future__ import annotations

import fcntl
import os
import re
from pathlib import Path

from taxitest.errors import FAULT_ERRNOS, InputError, RunFault

LOCK_NAME = ".taxitest.lock"
RESERVE_NAME = ".taxitest.reserve"
RESERVE_BYTES = 16 * 1024  # room for metrics.json and error.txt on a disk the log has filled
RESULTS_ROOT = Path("results")
MAX_FOLDER_NAME = 100  # characters (all ASCII) of a folder made from a name
# What an earlier run may have left in a folder; removed when a run claims it, so that nothing of an
# earlier run passes for this one's.
RUN_FILES = ("scenario.toml", "log.csv", "columns.csv", "metrics.json", "error.txt", "trajectory.png", "barriers.png",
             "inputs.png")


def folder_name(name: str) -> str:
    """A scenario name as one safe path component: ASCII letters, digits, '.', '-' and '_' are kept,
    anything else becomes '_'; no leading dot; at most MAX_FOLDER_NAME characters; never empty."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]", "_", name).lstrip(".")[:MAX_FOLDER_NAME]
    return cleaned or "run"


def default_out_dir(name: str, root: Path = RESULTS_ROOT) -> Path:
    """results/<folder_name(name)>: always directly under root."""
    return Path(root) / folder_name(name)


class ResultsFolder:
    """`with ResultsFolder(path) as folder:` creates the folder and holds its lock until the block ends."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fd: int | None = None

    def __enter__(self) -> "ResultsFolder":
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK_NAME, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            where = exc.filename or self.path
            if exc.errno in FAULT_ERRNOS:
                raise RunFault(f"{where}: cannot make the results folder: {exc.strerror}") from None
            raise InputError(f"{where}: cannot use as a results folder: {_what_is_there(Path(where), exc)}; "
                             f"expected a folder this user may write (--out)") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_pid(fd)
            os.close(fd)
            raise InputError(f"{self.path}: results folder is in use by another run{holder}; expected a folder "
                             f"of its own (give --out another folder, or wait for that run to end)") from None
        except OSError as exc:
            os.close(fd)
            raise InputError(f"{self.path / LOCK_NAME}: cannot lock the results folder: {exc.strerror}") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass  # the pid is for the message only
        self._fd = fd
        try:
            self._set_aside()
        except BaseException:
            self.__exit__()
            raise
        return self

    def _set_aside(self):
        """Write the reserve: RESERVE_BYTES that release_reserve() gives back to the verdict."""
        reserve = self.path / RESERVE_NAME
        try:
            fd = os.open(reserve, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o644)
            try:
                data = bytes(RESERVE_BYTES)
                done = 0
                while done < len(data):
                    done += os.write(fd, data[done:])
            finally:
                os.close(fd)
        except OSError as exc:
            reserve.unlink(missing_ok=True)
            raise RunFault(f"{reserve}: cannot set aside {RESERVE_BYTES // 1024} KiB for the run's metrics: "
                           f"{exc.strerror}") from None

    def release_reserve(self):
        """Free the reserve (just before the verdict is written)."""
        (self.path / RESERVE_NAME).unlink(missing_ok=True)

    def clear(self, names=RUN_FILES):
        """Remove what an earlier run left (only the files a run writes; nothing else in the folder)."""
        for name in names:
            (self.path / name).unlink(missing_ok=True)

    def __exit__(self, *exc):
        if self._fd is not None:
            try:
                self.release_reserve()
            except OSError:
                pass  # a folder gone from under the run
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
        return False


def _what_is_there(path: Path, exc: OSError) -> str:
    """Why a path is not a folder, in words (FileExistsError alone says "File exists")."""
    if isinstance(exc, FileExistsError):
        if path.is_symlink() and not path.exists():
            return "a symbolic link to nothing (its target is missing or links back to itself)"
        if path.exists() and not path.is_dir():
            return "a file is there, not a folder"
    return exc.strerror or str(exc)


def check_not_inside(folder: Path, *inputs: str | Path) -> None:
    """Refuse a results folder in which one of the input files has the name of a run's file: claiming the
    folder would delete it (e.g. `run d/scenario.toml --out d`)."""
    for given in inputs:
        path = Path(given)
        if path.name in RUN_FILES and path.exists() and folder.exists() and \
                path.resolve().parent == Path(folder).resolve():
            raise InputError(f"--out {folder}: {path} is in it and a run's results replace its {path.name}; "
                             f"expected another folder (or rename the input)")


def _read_pid(fd: int) -> str:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return ""
    return f" (pid {text})" if text.isdigit() else ""


def write_file(path: Path, text: str):
    """Write text to path atomically (a temporary file renamed over it): readers see all of it or none."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
