"""MAVLink for traffic: one system per aircraft on the same links, ADSB_VEHICLE for the others; a real
ground station (MAVProxy) as the peer."""

from __future__ import annotations

import socket
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ground_station import MavProxy

from taxitest.frames import LocalFrame
from taxitest.interfaces import ControlInfo, Pose, RunInfo, StepRecord
from taxitest.mavlink import link
from taxitest.mavlink.tlog import TlogWriter
from taxitest.traffic.telemetry import ADSB_ICAO_BASE, TrafficTelemetry, make_traffic_telemetry

AIRCRAFT = [("ego", 11.0), ("b737", 28.9)]
KLAF = (40.412304, -86.936898)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def klaf_run() -> RunInfo:
    return RunInfo("klaf-traffic", LocalFrame(*KLAF), 185.9, np.array([[0.0, 0.0], [100.0, 0.0]]), Pose(0, 0, 0, 0))


def straight_records(n: int, dt: float = 0.1) -> list[StepRecord]:
    """Eastward at 3 m/s along y = 0."""
    out = []
    for k in range(n):
        x = np.array([3.0 * k * dt, 0.0, 3.0, 0.0, 0.0, 0.0])
        out.append(StepRecord(k * dt, x, np.zeros(2), x[:2].copy(), 0.0, 10.0, 50.0, 0.0, ControlInfo(), {}))
    return out


def messages_in(path: Path) -> list:
    log = link.mavutil().mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


def stream(telemetry, seconds: float, dt: float = 0.1) -> None:
    records = straight_records(int(seconds / dt))
    ego, other = telemetry.channel("ego"), telemetry.channel("b737")
    ego.start(klaf_run())
    other.start(klaf_run())
    for rec in records:
        other.update(replace(rec, x=rec.x + np.array([0.0, 60.0, 0, 0, 0, 0])))
        telemetry.observe("tug", rec.t, np.array([20.0, -30.0, 2.0, 0.0, 0.0, 0.0]))
        ego.update(rec)
    telemetry.close()


def test_each_aircraft_is_its_own_system_and_the_ego_reports_the_others_as_adsb(tmp_path):
    tlog = tmp_path / "run.tlog"
    telemetry = TrafficTelemetry([], TlogWriter(tlog), AIRCRAFT, ["tug"], base_system_id=3)
    stream(telemetry, 5.0)
    got = messages_in(tlog)
    positions = {}
    for m in got:
        if m.get_type() == "GLOBAL_POSITION_INT":
            positions.setdefault(m.get_srcSystem(), []).append(m)
    assert set(positions) == {3, 4}
    # the second system is 60 m north of the first: 60 m of latitude is 5.4e-4 degrees
    dlat = (positions[4][0].lat - positions[3][0].lat) * 1e-7
    assert dlat == pytest.approx(60.0 / 111_000.0, rel=0.02)
    heartbeats = {m.get_srcSystem() for m in got if m.get_type() == "HEARTBEAT"}
    assert heartbeats == {3, 4}
    adsb = [m for m in got if m.get_type() == "ADSB_VEHICLE"]
    assert adsb and {m.get_srcSystem() for m in adsb} == {3}
    callsigns = {m.callsign.rstrip("\x00") if isinstance(m.callsign, str) else m.callsign.decode().rstrip("\x00")
                 for m in adsb}
    assert callsigns == {"b737", "tug"}
    ml = link.dialect()
    by_name = {}
    for m in adsb:
        name = m.callsign if isinstance(m.callsign, str) else m.callsign.decode()
        by_name[name.rstrip("\x00")] = m
    assert by_name["b737"].emitter_type == ml.ADSB_EMITTER_TYPE_LARGE
    assert by_name["tug"].emitter_type == ml.ADSB_EMITTER_TYPE_SERVICE_SURFACE
    assert by_name["tug"].hor_velocity == 200 and by_name["tug"].flags & ml.ADSB_FLAGS_SIMULATED
    assert {m.ICAO_address for m in adsb} == {ADSB_ICAO_BASE + 1, ADSB_ICAO_BASE + 2}
    assert 8 <= len(adsb) <= 12 * 2  # 2 Hz for 5 s, for two others


def test_system_ids_beyond_255_are_refused():
    from taxitest.errors import InputError

    with pytest.raises(InputError, match="need system ids 255..256"):
        TrafficTelemetry([], None, AIRCRAFT, [], base_system_id=255)


def test_run_check_refuses_system_ids_beyond_255_as_the_run_does_and_the_run_writes_no_tlog(tmp_path):
    """`run --check` said ok to --mavlink-sysid 255 for two aircraft, which the run then refused (leaving an
    empty tlog behind)."""
    import sys

    root = Path(__file__).resolve().parents[2]
    scenario = str(root / "scenarios" / "traffic" / "klaf_crossing.toml")
    tlog = tmp_path / "run.tlog"
    for extra in (["--check"], ["--out", str(tmp_path / "r"), "--quiet"]):
        done = subprocess.run([sys.executable, "-m", "taxitest", "run", scenario, "--tlog", str(tlog),
                               "--mavlink-sysid", "255", *extra], capture_output=True, text=True, cwd=root, timeout=300)
        assert done.returncode == 2, done.stdout + done.stderr
        assert "need system ids 255..256" in done.stderr and done.stderr.count("\n") == 1
        assert not tlog.exists() and not (tmp_path / "r").exists()


@pytest.mark.slow
def test_mavproxy_sees_two_vehicles(tmp_path):
    port = free_port()
    telemetry = make_traffic_telemetry([f"udpout:127.0.0.1:{port}"], None, AIRCRAFT, ["tug"], system_id=1)
    records = straight_records(400)
    seen: set[int] = set()
    with MavProxy(tmp_path, port) as gcs:
        ego, other = telemetry.channel("ego"), telemetry.channel("b737")
        ego.start(klaf_run())
        other.start(klaf_run())
        deadline = time.monotonic() + 25.0
        k = 0
        while time.monotonic() < deadline and seen != {1, 2} and gcs.running():
            rec = replace(records[k % len(records)], t=k * 0.1)
            other.update(replace(rec, x=rec.x + np.array([0.0, 60.0, 0, 0, 0, 0])))
            ego.update(rec)
            k += 1
            time.sleep(0.02)
            if k % 25 == 0 and gcs.tlog.exists():
                logged = messages_in(gcs.tlog)
                seen = {m.get_srcSystem() for m in logged if m.get_type() == "GLOBAL_POSITION_INT"}
        telemetry.close()
    out = gcs.output()
    got = messages_in(gcs.tlog)
    systems = {m.get_srcSystem() for m in got if m.get_type() == "GLOBAL_POSITION_INT"}
    assert systems == {1, 2}, f"MAVProxy logged positions from {systems}; output:\n{out[-2000:]}"
    gpi = next(m for m in got if m.get_type() == "GLOBAL_POSITION_INT")
    assert abs(gpi.lat * 1e-7 - KLAF[0]) < 0.01 and abs(gpi.lon * 1e-7 - KLAF[1]) < 0.01
    assert "Detected vehicle 1:1" in out and "Detected vehicle 2:1" in out
