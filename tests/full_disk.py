"""A fake file system that fills up, for fault tests: it holds one results folder and its subfolders
(traffic/), writes to files in them get what is left and then ENOSPC, and deleting a file frees its blocks."""

from __future__ import annotations

import builtins
import errno
import os
from pathlib import Path

BLOCK = 4096  # [bytes] whole blocks are allocated, as on a real disk


class FullDisk:
    """`capacity` bytes for `folder` and everything under it, through os.write and open()."""

    def __init__(self, folder: Path, capacity: int, monkeypatch):
        self.folder, self.capacity = Path(folder), capacity
        self._write, self._open = os.write, builtins.open
        monkeypatch.setattr(os, "write", self.write)
        monkeypatch.setattr(builtins, "open", self.open)

    def holds(self, path) -> bool:
        return self.folder == Path(path).parent or self.folder in Path(path).parents

    def used(self) -> int:
        return sum(-(-f.stat().st_size // BLOCK) * BLOCK for f in self.folder.rglob("*") if f.is_file())

    def room(self, size: int) -> int:
        """Bytes that fit at the end of a file of `size` bytes."""
        return self.capacity - self.used() + (-(-size // BLOCK) * BLOCK - size)

    def write(self, fd, data):
        try:
            inside = self.holds(os.readlink(f"/proc/self/fd/{fd}"))
        except OSError:
            inside = False
        if not inside:
            return self._write(fd, data)
        free = self.room(os.fstat(fd).st_size)
        if free <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._write(fd, bytes(data[:free]))

    def open(self, file, mode="r", *args, **kw):
        fh = self._open(file, mode, *args, **kw)
        if isinstance(file, (str, Path)) and self.holds(file) and any(c in mode for c in "wax+"):
            return _Filling(fh, self)
        return fh


class _Filling:
    """A file object on the FullDisk: a write fails with ENOSPC when it does not fit."""

    def __init__(self, fh, disk: FullDisk):
        self._fh, self._disk = fh, disk

    def write(self, data):
        self._fh.flush()
        size = len(data.encode() if isinstance(data, str) else data)
        if size > self._disk.room(os.fstat(self._fh.fileno()).st_size):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._fh.write(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()

    def __iter__(self):
        return iter(self._fh)

    def __getattr__(self, name):
        return getattr(self._fh, name)
