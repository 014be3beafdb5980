"""TelemetrySink batches: the steps of a run at full speed are streamed in batches, a paced run's at once, and
either way the stream is the same; a failure stops the telemetry, not the run; Ctrl-C and SIGTERM keep the
stream."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from taxitest.mavlink import make_sinks
from taxitest.mavlink.telemetry import BATCH_S, TelemetrySink
from taxitest.mavlink.tlog import TlogWriter

from mavlink_helpers import klaf_run, straight_records


def _read(path):
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m.get_msgbuf())
    return out


def _feed(sink, records, gap=0.0):
    sink.start(klaf_run())
    for record in records:
        if gap:
            time.sleep(gap)
        sink.update(record)
    sink.close()


def test_batched_and_paced_steps_stream_the_same_packets(tmp_path):
    records = straight_records(40)
    _feed(make_sinks([], tmp_path / "fast.tlog")[0], records)
    _feed(make_sinks([], tmp_path / "slow.tlog")[0], records, gap=BATCH_S / 4)  # several batches
    _feed(make_sinks([], tmp_path / "paced.tlog", paced=True)[0], records)
    fast, slow, paced = (_read(tmp_path / f"{name}.tlog") for name in ("fast", "slow", "paced"))
    assert len(fast) > 100 and fast == slow == paced


def test_a_step_is_copied_when_taken(tmp_path):
    """A batch is streamed after the loop went on: what a later step changes in place must not reach it."""
    _feed(make_sinks([], tmp_path / "kept.tlog")[0], straight_records(40))
    sink = make_sinks([], tmp_path / "changed.tlog")[0]
    sink.start(klaf_run())
    for record in straight_records(40):
        sink.update(record)
        record.x[:] = 1e3
        record.raw["throttle"] = 0.9
    sink.close()
    assert _read(tmp_path / "changed.tlog") == _read(tmp_path / "kept.tlog")


def test_a_full_disk_under_the_tlog_stops_the_telemetry_not_the_run(capfd):
    sink = TelemetrySink([], TlogWriter("/dev/full"))
    _feed(sink, straight_records(5000))  # far more than the file's buffer holds
    err = capfd.readouterr().err
    assert err.count("taxitest: telemetry stopped: OSError") == 1 and "No space left" in err, err


class _InterruptingTlog(TlogWriter):
    """A tlog that sends this process SIGINT (a Ctrl-C) while its `at`-th packet is written."""

    def __init__(self, path, at):
        super().__init__(path)
        self.at = at

    def write(self, t_sim, packet):
        super().write(t_sim, packet)
        if self.packets == self.at:
            os.kill(os.getpid(), signal.SIGINT)


@pytest.mark.parametrize("where", ["update", "close"])
def test_ctrl_c_waits_for_the_batch_and_for_close(tmp_path, where):
    """A Ctrl-C in the middle of a batch is raised after it: the interrupted step is streamed whole, as are the
    steps before it, and close() still ends the stream properly."""
    records = straight_records(40)
    sink = TelemetrySink([], _InterruptingTlog(tmp_path / "cut.tlog", at=25), paced=where == "update")
    sink.start(klaf_run())
    taken = 0
    with pytest.raises(KeyboardInterrupt):
        for record in records:
            taken += 1
            sink.update(record)
        sink.close()
    if where == "update":
        assert taken < len(records)
        sink.close()
    _feed(make_sinks([], tmp_path / "whole.tlog", paced=True)[0], records[:taken])
    cut, whole = _read(tmp_path / "cut.tlog"), _read(tmp_path / "whole.tlog")
    assert len(cut) > 25 and cut == whole


def test_a_tlog_without_links_needs_no_pymavlink(tmp_path):
    """Recording alone packs every message itself: pymavlink (0.2 s to import) is never imported."""
    code = (f"import sys; sys.path.insert(0, {str(__file__.rsplit('/', 1)[0])!r})\n"
            "from mavlink_helpers import klaf_run, straight_records\n"
            "from taxitest.mavlink import make_sinks\n"
            f"(sink,) = make_sinks([], {str(tmp_path / 'run.tlog')!r})\n"
            "sink.start(klaf_run())\n"
            "[sink.update(r) for r in straight_records(30)]\n"
            "sink.close()\n"
            "print(sorted(m for m in sys.modules if m.startswith('pymavlink')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert len(_read(tmp_path / "run.tlog")) > 30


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


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl_c", "sigterm"])
def test_an_interrupted_run_keeps_its_stream_and_prints_no_traceback(tmp_path, signum):
    """Ctrl-C in a terminal (or SIGTERM) reaches the whole process group. The run must stop with its own exit
    code (1: stopped early), keep its log, print no traceback, and close its tlog properly after the steps
    it streamed (the last packet is the run's closing STATUSTEXT)."""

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
            os.killpg(proc.pid, signum)  # what a terminal's Ctrl-C does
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
    assert len(packets) > 20 and b"finished" in packets[-1]  # the sink was closed, after the last step


def _datagrams(gcs, timeout):
    out = []
    gcs.settimeout(timeout)
    while True:
        try:
            out.append(gcs.recv(65536))
        except socket.timeout:
            return out


def test_a_paced_run_streams_each_step_at_once():
    """In a paced run (--realtime) each step reaches the link before the next one is made."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        (sink,) = make_sinks([f"udpout:127.0.0.1:{gcs.getsockname()[1]}"], None, paced=True)
        sink.start(klaf_run())
        assert _datagrams(gcs, 5.0)[:1]  # the run's opening STATUSTEXT
        for record in straight_records(4):
            sink.update(record)
            gcs.settimeout(5.0)
            assert gcs.recv(65536)  # this step's messages, while the run is still going
        sink.close()
        assert b"finished" in _datagrams(gcs, 0.5)[-1]


def test_a_run_at_full_speed_sends_few_datagrams_and_all_at_close():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        (sink,) = make_sinks([f"udpout:127.0.0.1:{gcs.getsockname()[1]}"], None)
        records = straight_records(100)
        _feed(sink, records)
        datagrams = _datagrams(gcs, 0.5)
    assert b"finished" in datagrams[-1]
    assert 1 < len(datagrams) < len(records) / 4 and sum(map(len, datagrams)) > 100 * 30
