"""Telemetry sink: message contents, deterministic decimation, tlog read-back, ground-station requests."""

from __future__ import annotations

import math
import time

import pytest

from taxitest.errors import InputError
from taxitest.mavlink import link, make_sinks
from taxitest.mavlink.messages import centidegrees, vehicle_state
from taxitest.mavlink.telemetry import BATCH_S, RateSchedule
from taxitest.mavlink.tlog import TlogWriter

from mavlink_helpers import KLAF_ELEVATION, free_port, klaf_run, straight_records


def read_tlog(path):
    mu = link.mavutil()
    log = mu.mavlink_connection(str(path))
    out = []
    while True:
        msg = log.recv_match()
        if msg is None:
            return out
        out.append(msg)


def run_sink(sink, info, records):
    sink.start(info)
    for r in records:
        sink.update(r)
    sink.close()


def test_tlog_reads_back_with_positions_of_the_run(tmp_path):
    info, records = klaf_run(), straight_records(50)
    path = tmp_path / "run.tlog"
    (sink,) = make_sinks([], path, rates={"GLOBAL_POSITION_INT": 10.0})
    run_sink(sink, info, records)
    msgs = read_tlog(path)
    gpi = [m for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"]
    assert len(gpi) == 50  # 10 Hz on a 10 Hz run: every step
    assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in gpi)
    for m, r in zip(gpi, records):
        lat, lon = info.frame.to_geodetic(r.x[0], r.x[1])
        assert m.lat == pytest.approx(lat * 1e7, abs=1.0)
        assert m.lon == pytest.approx(lon * 1e7, abs=1.0)
        assert m.alt == round(KLAF_ELEVATION * 1000)
        assert m.time_boot_ms == round(r.t * 1000)
        assert m.vx == round(r.x[3] * 100) and m.vy == round(r.x[2] * 100)  # NED: north, east
        assert m.hdg == centidegrees(90.0 - math.degrees(r.x[4]))
    # tlog timestamps are start wall time + simulated time
    stamps = [m._timestamp for m in gpi]
    assert stamps[-1] - stamps[0] == pytest.approx(records[-1].t - records[0].t, abs=1e-5)


def test_stream_rates_follow_simulated_time(tmp_path):
    path = tmp_path / "run.tlog"
    (sink,) = make_sinks([], path, rates={"ATTITUDE": 2.0, "GPS_RAW_INT": 2.0, "NAMED_VALUE_FLOAT": 2.0})
    run_sink(sink, klaf_run(), straight_records(50))  # 5 s of simulated time at 10 Hz
    kinds = [m.get_type() for m in read_tlog(path)]
    assert kinds.count("HEARTBEAT") == 5
    assert kinds.count("ATTITUDE") == 10
    assert kinds.count("VFR_HUD") == 20
    assert kinds.count("GPS_RAW_INT") == 10
    assert kinds.count("NAMED_VALUE_FLOAT") == 10 * 4 - 3  # h_obs_min = inf on every 4th step is not sent
    assert kinds.count("STATUSTEXT") == 2


def test_same_run_gives_the_same_stream(tmp_path):
    paths = [tmp_path / "a.tlog", tmp_path / "b.tlog"]
    for p in paths:
        (sink,) = make_sinks([], p)
        run_sink(sink, klaf_run(), straight_records(30))
    a, b = (read_tlog(p) for p in paths)
    assert [m.get_msgbuf() for m in a] == [m.get_msgbuf() for m in b]


def test_schedule_decimates_by_slot():
    sched = RateSchedule({"X": 4.0})
    times = [k * 0.1 for k in range(20)]
    assert [t for t in times if sched.due("X", t)] == pytest.approx([0.0, 0.3, 0.5, 0.8, 1.0, 1.3, 1.5, 1.8])


def test_due_now_says_what_due_says_for_every_stream():
    rates = {"A": 1.0, "B": 4.0, "C": 10.0, "D": 0.0, "E": 3.3}
    one, each = RateSchedule(rates), RateSchedule(rates)
    for k in range(400):
        t = k * 0.1 + (0.05 if k % 7 == 0 else 0.0)
        assert one.due_now(t) == [name for name in rates if each.due(name, t)]


def test_fields_are_clamped_and_wrapped():
    from taxitest.mavlink import layouts, messages

    ml = link.dialect()
    info = klaf_run()
    x = [0.0, 0.0, 500.0, -500.0, math.pi / 2 + 1e-12, 0.0]  # absurd speed, heading exactly north
    s = vehicle_state(1e7, x, info.frame, 185.0)
    gpi = layouts.to_message(ml, messages.global_position_int(s))
    gpi.pack(link.encoder(1, 1))  # would raise struct.error on any out-of-range field
    assert gpi.vx == -32768 and gpi.vy == 32767
    assert 0 <= gpi.hdg <= 35999
    assert gpi.time_boot_ms == (10**10) & 0xFFFFFFFF
    assert centidegrees(359.999) == 0 and centidegrees(-0.01) == 35999


def test_bad_options_are_one_line_errors(tmp_path):
    with pytest.raises(InputError, match="ATTITUD"):
        make_sinks([], tmp_path / "x.tlog", rates={"ATTITUD": 2.0})
    with pytest.raises(InputError, match="sysid"):
        make_sinks([], tmp_path / "x.tlog", system_id=0)
    (tmp_path / "a-file").touch()
    with pytest.raises(InputError, match="tlog"):
        TlogWriter(tmp_path / "a-file" / "inside.tlog")
    with pytest.raises(InputError, match="nonsense"):
        make_sinks(["nonsense:://"], None)


@pytest.mark.parametrize("paced", [True, False], ids=["paced", "batched"])
def test_answers_parameters_and_mission_over_udp(paced):
    """A fake ground station binds UDP, the sink sends to it and answers its requests (a paced run's at the next
    step, a faster run's with its next batch)."""
    mu = link.mavutil()
    port = free_port()
    gcs = mu.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    (sink,) = make_sinks([f"udpout:127.0.0.1:{port}"], None, paced=paced)
    info = klaf_run()
    records = straight_records(40)
    sink.start(info)
    sink.update(records[0])
    if not paced:
        time.sleep(BATCH_S)
        sink.update(records[1])  # the first batch
    assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=2) is not None
    gcs.mav.param_request_list_send(1, 1)
    gcs.mav.mission_request_list_send(1, 1, 0)
    got = {"PARAM_VALUE": [], "MISSION_COUNT": [], "MISSION_ITEM_INT": []}
    deadline = time.monotonic() + 3.0
    k = 1
    while time.monotonic() < deadline and len(got["MISSION_ITEM_INT"]) < 3:
        sink.update(records[min(k, len(records) - 1)])
        k += 1
        while (m := gcs.recv_msg()) is not None:
            if m.get_type() in got:
                got[m.get_type()].append(m)
            if m.get_type() == "MISSION_COUNT":
                for seq in range(m.count):
                    gcs.mav.mission_request_int_send(1, 1, seq, 0)
        time.sleep(0.005)
    sink.close()
    gcs.close()
    assert len(got["PARAM_VALUE"]) == len(sink.params) and got["PARAM_VALUE"][0].param_count == len(sink.params)
    assert got["MISSION_COUNT"][0].count == 3
    items = sorted(got["MISSION_ITEM_INT"], key=lambda m: m.seq)
    lat, lon = info.frame.to_geodetic(100.0, 80.0)
    assert items[2].x == round(lat * 1e7) and items[2].y == round(lon * 1e7)


def test_udp_datagrams_carry_exactly_the_recorded_packets(tmp_path):
    """Batching packs a step into one datagram: the bytes on the wire are the tlog's packets, in order,
    with consecutive sequence numbers, and a pymavlink peer decodes every one."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(0.5)
        sinks = make_sinks([f"udpout:127.0.0.1:{gcs.getsockname()[1]}"], tmp_path / "run.tlog")
        run_sink(sinks[0], klaf_run(), straight_records(30))
        datagrams = []
        try:
            while True:
                datagrams.append(gcs.recv(65536))
        except socket.timeout:
            pass
    data = (tmp_path / "run.tlog").read_bytes()
    packets, i = [], 0
    while i < len(data):
        length = data[i + 9]  # after the 8-byte stamp: 0xFD, payload length
        packets.append(data[i + 8:i + 8 + 12 + length])
        i += 8 + 12 + length
    assert b"".join(datagrams) == b"".join(packets)
    assert len(datagrams) < len(packets) and max(map(len, datagrams)) <= 1500
    assert [p[4] for p in packets] == [k % 256 for k in range(len(packets))]
    parser = link.encoder(255, 190)
    decoded = [m for d in datagrams for m in (parser.parse_buffer(d) or [])]
    assert len(decoded) == len(packets) == sinks[0].sent
