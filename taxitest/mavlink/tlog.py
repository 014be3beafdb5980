"""Telemetry logs (.tlog): repeated [uint64 big-endian µs since the Unix epoch][one MAVLink packet].

This is the format mavlogdump, MAVProxy, MAVExplorer and QGroundControl's replay read. The
writer stores what we send (pymavlink's own logfile only records what it receives). Timestamps
are the run's start wall time plus simulated time, so a replay plays in simulated time. A run holds an
flock lock on its tlog until it closes it: a second run given the same file is refused in one line (before it
truncates anything), as two writers would interleave their packets into one plausible-looking file.
"""

from __future__ import annotations

import fcntl
import os
import stat
import struct
import time
from pathlib import Path

from taxitest.errors import InputError

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append-only tlog file; epoch [s since the Unix epoch] is the wall time of simulated t = 0."""

    def __init__(self, path: Path, epoch: float | None = None):
        self.path = Path(path)
        self.epoch = time.time() if epoch is None else float(epoch)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o666)  # not truncated before the lock is held
        except OSError as exc:
            raise InputError(f"--tlog {self.path}: cannot write the file ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(f"--tlog {self.path}: another run is writing this tlog; expected a file of its own, "
                             f"or wait until that run ends") from None
        if stat.S_ISREG(os.fstat(fd).st_mode):  # a device (/dev/null, /dev/full) has nothing to truncate
            os.ftruncate(fd, 0)
        self._file = os.fdopen(fd, "wb")
        self.packets = 0
        self._stamped: tuple[float, bytes] | None = None  # the last simulated time [s] and its stamp

    def write(self, t_sim: float, packet: bytes) -> None:
        """Record one packed MAVLink packet sent at simulated time t_sim [s]."""
        if self._stamped is None or self._stamped[0] != t_sim:  # a step's packets share one time
            self._stamped = (t_sim, _STAMP.pack(int(round((self.epoch + t_sim) * 1e6))))
        self._file.write(self._stamped[1] + packet)
        self.packets += 1

    def flush(self) -> None:
        """Hand what was written to the OS (a reader following the file sees it, a killed run keeps it)."""
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
