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


CTRL_C_SCENARIO = """
name = "ctrl_c"
airport = "KLAF"
aircraft = "unicycle"
duration = 60.0
[route]
line = [[-1122.8, 174.5], [-1024.3, 157.2]]
speed = 1.0
[controller]
type = "pid_cbf"
[plant]
type = "unicycle"
[output]
plots = false
"""


def test_ctrl_c_with_mavlink_ends_the_telemetry_child_quietly(tmp_path):
    """Ctrl-C in a terminal reaches the whole process group, the telemetry child too. The run must stop with
    its own exit code (1: stopped early), keep its log, print no traceback, and the child must still close
    its tlog properly (its last packet is the run's closing STATUSTEXT)."""
    import os
    import signal
    import socket
    import subprocess
    import sys

    scenario = tmp_path / "ctrl_c.toml"
    scenario.write_text(CTRL_C_SCENARIO)
    out, tlog = tmp_path / "out", tmp_path / "run.tlog"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as drain:
        drain.bind(("127.0.0.1", 0))
        proc = subprocess.Popen(
            [sys.executable, "-m", "taxitest", "run", str(scenario), "--out", str(out), "--realtime", "4",
             "--mavlink", f"udpout:127.0.0.1:{drain.getsockname()[1]}", "--tlog", str(tlog)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # even if our own SIGINT is ignored
        try:
            deadline = time.monotonic() + 60
            log = out / "log.csv"
            while time.monotonic() < deadline and proc.poll() is None:
                if log.exists() and len(log.read_text().splitlines()) > 20:
                    break
                time.sleep(0.1)
            assert proc.poll() is None, proc.communicate()
            os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
            stdout, stderr = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert len(stderr.strip().splitlines()) <= 1, stderr
    assert proc.returncode == 1 and "ctrl_c: interrupted" in stdout, stdout + stderr
    assert len((out / "log.csv").read_text().splitlines()) > 20
    packets = _read(tlog)
    assert len(packets) > 20 and b"finished" in packets[-1]  # the child closed the sink, after the last record


def test_records_cross_the_pipe_unchanged():
    """pack_record/unpack_records keep every field a sink is given, in order, status texts of any length."""
    from dataclasses import replace

    from taxitest.interfaces import ControlInfo
    from taxitest.mavlink.background import pack_record, unpack_records

    statuses = ["ok", "", "slack: 0.3 m über", "x" * 300, "solver_error"]
    records = [replace(r, info=ControlInfo(status=s, solve_ms=2.5)) for r, s in zip(straight_records(5), statuses)]
    back = unpack_records(b"".join(pack_record(r) for r in records))
    assert len(back) == len(records)
    for a, b in zip(records, back):
        assert (b.t, b.theta_ref, b.h_ref, b.h_obs_min, b.cross_track) == (a.t, a.theta_ref, a.h_ref, a.h_obs_min,
                                                                          a.cross_track)
        assert list(b.x) == list(a.x) and list(b.u) == list(a.u) and list(b.p_ref) == list(a.p_ref)
        assert (b.info.status, b.info.solve_ms, b.raw["throttle"]) == (a.info.status, 2.5, a.raw["throttle"])


def test_update_many_sends_the_packets_of_updates_one_by_one(tmp_path):
    """A batch streams exactly what its records streamed one at a time (TelemetrySink, in process)."""
    records = straight_records(60)
    _feed(make_sinks([], tmp_path / "one.tlog")[0], records)
    sink = make_sinks([], tmp_path / "many.tlog")[0]
    sink.start(klaf_run())
    for i in range(0, len(records), 17):
        sink.update_many(records[i:i + 17])
    sink.close()
    assert _read(tmp_path / "one.tlog") == _read(tmp_path / "many.tlog")


def test_a_paced_run_streams_each_step_at_once(tmp_path):
    """Control steps further apart than PACED_GAP_S (a --realtime run) reach the link before the next one is
    made, not at the end of a batch; close() sends what a batch still held."""
    import socket

    from taxitest.mavlink.background import PACED_GAP_S

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(5.0)
        sink = BackgroundSink(make_sinks([f"udpout:127.0.0.1:{gcs.getsockname()[1]}"], None)[0])
        sink.start(klaf_run())
        gcs.recv(4096)  # the run's opening STATUSTEXT
        for record in straight_records(4):
            time.sleep(2 * PACED_GAP_S)
            sink.update(record)
            assert gcs.recv(4096)  # this step's messages, while the run is still going
        for record in straight_records(40)[4:]:
            sink.update(record)  # full speed: batched (unless the machine stalls this loop)
        sink.close()
        gcs.settimeout(5.0)
        rest = []
        while True:
            try:
                rest.append(gcs.recv(4096))
            except socket.timeout:
                break
            gcs.settimeout(0.3)
    assert rest and b"finished" in rest[-1]
