"""`taxitest run ... --tlog FILE`: the recorded stream reads back with pymavlink and matches log.csv."""

from pathlib import Path

import numpy as np
import pytest

from taxitest.cli import main
from taxitest.frames import LocalFrame
from taxitest.recorder import read_log

SCENARIO = (
    'name = "runway_tlog"\nairport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\nspeed = 3.0\n'
    "[output]\nplots = false\n"
)
KLAF_REF = (40.412304, -86.936898)


def test_tlog_positions_match_the_log(tmp_path):
    from pymavlink import mavutil

    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    tlog = tmp_path / "run.tlog"
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--tlog", str(tlog), "--mavlink-sysid", "42",
                 "--mavlink-rate", "GLOBAL_POSITION_INT=10"]) == 0
    log = read_log(out / "log.csv")
    frame = LocalFrame(*KLAF_REF, 184.65)
    lat, lon = frame.to_geodetic(np.asarray(log["x"]), np.asarray(log["y"]))
    by_time = {round(t * 1000): i for i, t in enumerate(log["t"])}

    conn = mavutil.mavlink_connection(str(tlog))
    matched = 0
    while (msg := conn.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        assert msg.get_srcSystem() == 42
        i = by_time.get(msg.time_boot_ms)
        assert i is not None, msg.time_boot_ms
        assert abs(msg.lat / 1e7 - lat[i]) < 2e-7 and abs(msg.lon / 1e7 - lon[i]) < 2e-7
        matched += 1
    # 10 Hz stream over the whole run: one position per logged control step
    assert matched >= 0.9 * len(log["t"])


def test_a_second_run_on_the_same_tlog_is_refused_before_it_truncates_the_first(tmp_path):
    from taxitest.errors import InputError
    from taxitest.mavlink.tlog import TlogWriter

    path = tmp_path / "run.tlog"
    first = TlogWriter(path, epoch=0.0)
    first.write(0.0, b"\xfd\x00packet")
    first.flush()
    with pytest.raises(InputError, match="another run is writing this tlog"):
        TlogWriter(path, epoch=0.0)
    assert path.read_bytes() == bytes(8) + b"\xfd\x00packet"  # the first run's file untouched
    first.close()
    again = TlogWriter(path, epoch=0.0)  # free once the first run closed it: truncated, written anew
    again.close()
    assert path.read_bytes() == b""


def test_a_tlog_on_a_device_is_written_without_truncating_it():
    from taxitest.mavlink.tlog import TlogWriter

    writer = TlogWriter(Path("/dev/null"), epoch=0.0)
    writer.write(0.0, b"x")
    writer.close()
