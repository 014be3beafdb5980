"""The user's cache folder and its files: where cached results live, how they are written and keyed.

The folder is $TAXITEST_CACHE_DIR, else $XDG_CACHE_HOME/taxitest, else ~/.cache/taxitest (the same root as
the compiled MPC maps of taxitest.control.conic_map), one subfolder per kind of result. A file is written
to a temporary name beside its final one and renamed into place (atomic: two writers at once leave one whole
file, a reader never sees half of one); a writer killed before its rename leaves a temporary file, which
remove_stale_temporaries removes once it is STALE_TEMPORARY_S old. A key is a SHA-256 (digest_of) over what
shapes a result, including the source text of the code that computes it and the versions of the packages it
goes through, so a change to any of them is another key, never a stale hit.
"""

from __future__ import annotations

import hashlib
import os
import platform
import stat
import sys
import tempfile
import time
from pathlib import Path

from taxitest.versions import package_version

STALE_TEMPORARY_S = 600.0  # [s] a temporary file this old was left by a writer that was killed: removed


def cache_root() -> Path:
    """$TAXITEST_CACHE_DIR, else $XDG_CACHE_HOME/taxitest (an absolute one), else ~/.cache/taxitest."""
    explicit = os.environ.get("TAXITEST_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "taxitest"


def digest_of(text: str, files: tuple[Path, ...], packages: tuple[str, ...]) -> str | None:
    """SHA-256 over text, the bytes of each file, each package's version and the interpreter's build and machine
    (whose math library rounds the last digits; a cache folder may be shared between machines); None when a
    file cannot be read or a package is not installed (then nothing is cached)."""
    h = hashlib.sha256(text.encode())
    h.update(f"python={sys.version};machine={platform.machine()};".encode())
    try:
        for path in files:
            h.update(hashlib.sha256(Path(path).read_bytes()).digest())
    except OSError:
        return None
    for name in packages:
        version = package_version(name)
        if version is None:
            return None
        h.update(f"{name}={version};".encode())
    return h.hexdigest()


def read_cache_file(path: Path) -> bytes:
    """The bytes of a cache file; OSError when it is not a regular file (a FIFO or device put or linked in its
    place would block the run or never end: opened without waiting, then refused)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError(f"{path}: not a regular file")
        return fh.read()


def write_atomic(path: Path, data: bytes) -> None:
    """Write data to path atomically (a temporary file in the same folder, synced, renamed into place), made
    readable like any other file of the user's; the folder must exist. OSError when it cannot be written."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o644 & ~umask)  # mkstemp makes it private; a cache file is like any other
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def remove_stale_temporaries(path: Path) -> None:
    """Temporary files of path left by writers killed before their rename (older than STALE_TEMPORARY_S, so a
    writer still at work keeps its own)."""
    now = time.time()
    for tmp in Path(path).parent.glob(f".{Path(path).name}.*.tmp"):
        try:
            if now - tmp.stat().st_mtime > STALE_TEMPORARY_S:
                tmp.unlink()
        except OSError:
            pass
