"""log.csv is written in whole rows, kept in memory exactly as written, and survives a full disk."""

import errno
import math
import os

import numpy as np
import pytest

from taxitest import recorder as recorder_module
from taxitest.interfaces import ControlInfo, StepRecord
from taxitest.recorder import CsvRecorder, read_log
from taxitest.runner import StepStats


def _record(i: int, h_obs=math.inf):
    x = np.array([0.1 * i, 1.0 / 3.0, 1.0, 0.0, 0.2, 0.0])
    info = ControlInfo(status="optimal", solve_ms=1.25, active=("ref",) if i % 2 else ())
    return StepRecord(t=0.1 * i, x=x, u=np.array([1.0, -0.5]), p_ref=np.array([0.1 * i, 0.0]), theta_ref=0.2,
                      h_ref=31.9, h_obs_min=h_obs, cross_track=1 / 3, info=info, raw={"throttle": 0.25, "gear": "down"})


def _stats(i: int):
    return StepStats(h_ref_min=31.9 - i, h_obs_min=math.inf, violation_s=0.0)


def test_the_rows_in_memory_are_the_rows_in_the_file(tmp_path):
    rec = CsvRecorder(tmp_path / "log.csv", flush_interval=0.0)
    for i in range(50):
        rec(_record(i), _stats(i))
    rec.close()
    on_disk, in_memory = read_log(tmp_path / "log.csv"), rec.columns()
    assert rec.rows == rec.rows_written == 50
    for name, values in on_disk.items():
        if name == "active":
            assert [v for v in in_memory[name] if v] == [v for v in values if v]
            continue
        if isinstance(values[0], str):
            assert values == in_memory[name], name
        else:
            assert np.array_equal(values, in_memory[name], equal_nan=True), name
    assert in_memory["raw_gear"][0] == "down" and math.isnan(in_memory["h_obs_min_hold"][0])


def test_rows_wait_in_memory_until_the_flush_interval(tmp_path):
    path = tmp_path / "log.csv"
    rec = CsvRecorder(path, flush_interval=3600.0)
    for i in range(5):
        rec(_record(i), _stats(i))
    assert rec.rows == 5 and rec.rows_written == 0 and len(path.read_text().splitlines()) == 1  # the header
    rec.flush()
    assert len(path.read_text().splitlines()) == 6
    rec.close()


def test_a_row_logged_after_the_interval_writes_every_waiting_row_and_close_writes_the_rest(tmp_path, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(recorder_module.time, "monotonic", lambda: clock[0])
    path = tmp_path / "log.csv"
    rec = CsvRecorder(path, flush_interval=0.5)
    for i in range(3):
        clock[0] += 0.1
        rec(_record(i), _stats(i))
    assert rec.rows_written == 0
    clock[0] += 0.25  # 0.55 s since the recorder started: this row flushes all four
    rec(_record(3), _stats(3))
    assert rec.rows_written == 4 and len(path.read_text().splitlines()) == 5
    clock[0] += 0.1
    rec(_record(4), _stats(4))
    assert rec.rows_written == 4  # waits for the next interval, or the stop
    rec.close()
    assert rec.rows_written == 5 and len(path.read_text().splitlines()) == 6


class FullDisk:
    """os.write that takes `room` more bytes and then fails like a full disk (a short write first)."""

    def __init__(self, room: int):
        self.room = room
        self.real = os.write

    def __call__(self, fd, data):
        if self.room <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = self.real(fd, bytes(data[: self.room]))
        self.room -= n
        return n


@pytest.mark.parametrize("room", [0, 10, 500, 1234, 5000])
def test_a_full_disk_keeps_every_whole_row_and_names_the_file(tmp_path, monkeypatch, room):
    path = tmp_path / "log.csv"
    rec = CsvRecorder(path, flush_interval=0.0)
    rec(_record(0), _stats(0))  # header and first row go through
    monkeypatch.setattr(recorder_module.os, "write", FullDisk(room))
    with pytest.raises(OSError) as info:
        for i in range(1, 1000):
            rec(_record(i), _stats(i))
    assert info.value.filename == str(path) and info.value.errno == errno.ENOSPC
    monkeypatch.undo()
    rec.close()
    text = path.read_bytes()
    assert text.endswith(b"\n")  # no partial row
    log = read_log(path)
    assert len(log["t"]) == rec.rows_written and rec.rows_written >= 1
    assert np.allclose(log["t"], 0.1 * np.arange(rec.rows_written))
    assert len(rec.columns()["t"]) == rec.rows_written  # metrics see exactly the rows on disk


def test_an_old_log_is_removed_even_when_no_row_comes(tmp_path):
    old = tmp_path / "log.csv"
    old.write_text("t,x\n1,2\n")
    CsvRecorder(old).close()
    assert not old.exists()


def test_a_row_is_what_csv_writer_writes_also_when_a_cell_needs_quotes():
    # Rows without a comma, quote or line break are joined directly; any other goes through csv.writer.
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    texts = ["down", "a,b", 'say "up"', "two\nlines", "cr\rhere", "", " spaced ", "1.5", "\t", "'", "é"]
    for first in texts:
        for second in texts:
            cells = ["0.1", first, "", second, "-3e-05"]
            want = io.StringIO()
            csv.writer(want, lineterminator="\n").writerow(cells)
            assert recorder_module._csv_line(cells, buffer, writer) == want.getvalue()


def test_a_float_cell_has_nine_significant_digits_as_format_gives_them():
    rng = np.random.default_rng(7)
    values = rng.standard_normal(2000) * 10.0 ** rng.integers(-320, 308, 2000)
    for v in [*values, 0.0, -0.0, 5e-324, 1.7976931348623157e308, 1e16, 123456789.5, 5e-06]:
        assert recorder_module._fmt(float(v)) == recorder_module._fmt(np.float64(v)) == f"{float(v):.9g}"
    assert recorder_module._fmt(math.inf) == recorder_module._fmt(math.nan) == ""


def _kept_row_by_row(rows: list[list[str]], numeric: list[bool]) -> list[list]:
    """The kept columns by the rule, one row at a time: numbers parsed ("" is NaN); a column whose cell does not
    parse is text from there, its earlier numbers written as cells again."""
    columns = [[] for _ in numeric]
    text = [not n for n in numeric]
    for cells in rows:
        for i, cell in enumerate(cells):
            if text[i]:
                columns[i].append(cell)
                continue
            try:
                columns[i].append(float(cell) if cell else math.nan)
            except ValueError:
                columns[i] = [recorder_module._fmt(v) for v in columns[i]] + [cell]
                text[i] = True
    return columns


@pytest.mark.parametrize("parse_rows", [1, 7, 256])
def test_the_kept_columns_are_parsed_as_row_by_row_also_when_a_raw_number_turns_to_text(tmp_path, monkeypatch,
                                                                                         parse_rows):
    monkeypatch.setattr(recorder_module, "PARSE_ROWS", parse_rows)
    rec = CsvRecorder(tmp_path / "log.csv", flush_interval=0.0)
    modes = [1.5, 12345678901, math.nan, 2, "auto", 3.0, True]
    for i in range(40):
        r = _record(i, h_obs=math.inf if i % 3 else 2.5)
        mode = modes[min(i // 5, len(modes) - 1)] if i != 23 else "manual"
        rec(StepRecord(**{**r.__dict__, "raw": {"throttle": 0.25 * i, "gear": "down", "mode": mode}}), _stats(i))
    rec.close()
    import csv

    with open(tmp_path / "log.csv", newline="") as fh:
        header, *rows = list(csv.reader(fh))
    numeric = [name not in ("status", "active", "phase", "raw_gear") for name in header]
    want = dict(zip(header, _kept_row_by_row(rows, numeric)))
    got = rec.columns()
    assert list(got) == header
    for name in header:
        values = want[name]
        if name not in recorder_module.TEXT_COLUMNS and isinstance(values[0], str):
            try:  # columns() gives a text column back as numbers when every cell is one
                values = [float(v) if v != "" else math.nan for v in values]
            except ValueError:
                pass
        assert repr(got[name]) == repr(values), name
    assert isinstance(got["raw_mode"][0], str) and got["raw_mode"][:5] == ["1.5"] * 5
