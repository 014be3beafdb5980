"""A real ground station as the peer: headless MAVProxy receives the stream and logs it to its own tlog."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import pytest
from ground_station import MavProxy

from taxitest.mavlink import link, make_sinks

from mavlink_helpers import KLAF, free_port, klaf_run, straight_records


def gpi_from_tlog(path: Path, system_id: int) -> list:
    if not path.exists():
        return []
    log = link.mavutil().mavlink_connection(str(path))
    found = []
    while (m := log.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        if m.get_srcSystem() == system_id:
            found.append(m)
    return found


@pytest.mark.slow
def test_mavproxy_receives_the_stream_at_klaf(tmp_path):
    port = free_port()
    system_id = 7
    (sink,) = make_sinks([f"udpout:127.0.0.1:{port}"], None, system_id=system_id)
    records = straight_records(400)
    found = []
    with MavProxy(tmp_path, port) as gcs:
        sink.start(klaf_run())
        deadline = time.monotonic() + 25.0
        k = 0
        while time.monotonic() < deadline and len(found) < 5 and gcs.running():
            sink.update(replace(records[k % len(records)], t=k * 0.1))
            k += 1
            time.sleep(0.02)
            if k % 25 == 0:
                found = gpi_from_tlog(gcs.tlog, system_id)
        sink.close()
    out = gcs.output()
    found = gpi_from_tlog(gcs.tlog, system_id)
    assert len(found) >= 5, f"MAVProxy logged no GLOBAL_POSITION_INT from sysid {system_id}; output:\n{out[-2000:]}"
    lat, lon = found[0].lat * 1e-7, found[0].lon * 1e-7
    assert abs(lat - KLAF[0]) < 0.01 and abs(lon - KLAF[1]) < 0.01
    assert "Detected vehicle 7:1" in out
