"""BackgroundSink: the telemetry work moves to a child process and sends exactly the same stream."""

import time

from taxitest.mavlink import make_sinks
from taxitest.mavlink.background import BackgroundSink

from mavlink_helpers import klaf_run, straight_records


def _read(path):
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m.get_msgbuf())
    return out


def _feed(sink, records):
    sink.start(klaf_run())
    for record in records:
        sink.update(record)
    sink.close()


def test_same_packets_as_the_sink_in_process(tmp_path):
    records = straight_records(40)
    _feed(make_sinks([], tmp_path / "direct.tlog")[0], records)
    _feed(BackgroundSink(make_sinks([], tmp_path / "child.tlog")[0]), records)
    direct, child = _read(tmp_path / "direct.tlog"), _read(tmp_path / "child.tlog")
    assert len(direct) > 100 and child == direct


class Exploding:
    """A sink that fails on its third update."""

    def __init__(self):
        self.n = 0

    def start(self, info):
        pass

    def update(self, record):
        self.n += 1
        if self.n == 3:
            raise OSError("network is down")

    def close(self):
        pass


def test_a_failing_sink_never_blocks_or_breaks_the_run(capfd):
    sink = BackgroundSink(Exploding())
    started = time.monotonic()
    _feed(sink, straight_records(5000))  # far more than a pipe buffer holds
    assert time.monotonic() - started < 20.0
    assert "telemetry stopped: OSError: network is down" in capfd.readouterr().err


def test_a_tlog_without_links_numbers_its_packets(tmp_path):
    from pymavlink import mavutil

    _feed(make_sinks([], tmp_path / "only.tlog")[0], straight_records(20))
    conn, seqs = mavutil.mavlink_connection(str(tmp_path / "only.tlog")), []
    while (m := conn.recv_match()) is not None:
        seqs.append(m.get_seq())
    assert len(seqs) > 20 and seqs == [i % 256 for i in range(len(seqs))]
