"""Cache files that are not regular files (a FIFO put or linked in a cache file's place) are refused at
once by every cache's loader, not waited on (a FIFO with no writer blocked the run for ever)."""

from __future__ import annotations

import os
import threading

import pytest

from taxitest.airport import positions
from taxitest.control.conic_map import ConicMap
from taxitest.disk_cache import read_cache_file
from taxitest.routing import route_cache

LOADERS = {
    "read_cache_file": lambda path: read_cache_file(path),
    "route": lambda path: route_cache.load(path, "key"),
    "positions": lambda path: positions.load(path, "key"),
    "conic_map": lambda path: ConicMap.load(path, "key"),
}


@pytest.mark.parametrize("name", LOADERS)
@pytest.mark.parametrize("linked", [False, True])
def test_a_fifo_in_a_cache_files_place_is_refused_at_once(name, linked, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    path = tmp_path / "cache-file"
    if linked:
        path.symlink_to(fifo)
    else:
        path = fifo
    raised: list[BaseException] = []

    def load():
        try:
            LOADERS[name](path)
        except Exception as exc:  # noqa: BLE001 - any refusal will do; the loaders' callers catch them all
            raised.append(exc)

    reader = threading.Thread(target=load, daemon=True)
    reader.start()
    reader.join(10.0)
    if reader.is_alive():  # release the blocked reader before failing
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        reader.join(10.0)
        pytest.fail("the loader waited on a FIFO")
    assert raised, "a FIFO was read as a cache file"
