"""Writes a run's log.csv as it goes, one row per control step, and keeps the rows it wrote.

Rows are written whole: each row is formatted into one string and rows go to the file in batches:
with the first row logged FLUSH_INTERVAL_S of wall time or more after the last write (the loop logs a
row per control step, so at a run's pace rows wait at most that long plus one step), when
FLUSH_BYTES wait, and always when the recorder is closed (the run's end, whatever stops it). A run
killed outright keeps every row up to its last flush; a write that fails (a full disk) is cut back to
the last complete row and raised as an OSError naming log.csv.

The recorder also keeps, in memory, the values of the rows it wrote, exactly as written (parsed back
from the text); the run's metrics come from these, never from whatever file is at the path later.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from array import array
from pathlib import Path

import numpy as np

from taxitest.interfaces import StepRecord

BASE_COLUMNS = (
    "t", "x", "y", "vx", "vy", "theta", "omega", "speed", "x_est", "y_est", "theta_est", "speed_est", "u_F", "u_tau",
    "x_ref", "y_ref", "theta_ref", "h_ref", "h_obs_min", "h_ref_min_hold", "h_obs_min_hold", "violation_s",
    "cross_track", "tracking_error", "solve_ms", "status", "feasible", "slack", "slack_applied", "correction", "active",
    "phase",
    "robustness_min_hold",
    "iterations",
)
TEXT_COLUMNS = ("status", "active", "phase")
FLUSH_INTERVAL_S = 0.5  # [s] wall time a logged row may wait in memory before it is written
FLUSH_BYTES = 1 << 16  # rows are written at the latest when this many bytes wait
PARSE_ROWS = 256  # rows kept as cells before their numbers are parsed into the columns


class CsvRecorder:
    """Call as on_step(record, stats) from the loop; raw plant values become raw_<name> columns.

    An empty cell is a value that is not finite (NaN; h_obs_min without obstacles is +inf, also empty)."""

    def __init__(self, path: Path, flush_interval: float = FLUSH_INTERVAL_S):
        self.path = Path(path)
        self.path.unlink(missing_ok=True)  # a log left by an earlier run in this folder must not pass for this one
        self.flush_interval = flush_interval
        self._fd: int | None = None
        self._raw_keys: list[str] = []
        self._header: list[str] = []
        self._pending: list[bytes] = []
        self._pending_bytes = 0
        self._last_flush = time.monotonic()
        self._line = io.StringIO()
        self._writer = csv.writer(self._line, lineterminator="\n")
        self._values: dict[str, array | list] = {}
        self._columns: list[array | list] = []  # the same columns in the header's order
        self._unparsed: list[list[str]] = []  # rows' cells not yet in the columns (_parse)
        self.rows = 0  # rows logged
        self.rows_written = 0  # rows in the file, whole

    def __call__(self, record: StepRecord, stats) -> None:
        if self._fd is None:
            self._open(record)
        x, u, info, p_ref = _floats(record.x), _floats(record.u), record.info, _floats(record.p_ref)
        e = x if record.x_est is None else _floats(record.x_est)  # what the controller saw
        row = [
            record.t, x[0], x[1], x[2], x[3], x[4], x[5], math.hypot(x[2], x[3]),
            e[0], e[1], e[4], math.hypot(e[2], e[3]), u[0], u[1],
            p_ref[0], p_ref[1], record.theta_ref, record.h_ref, record.h_obs_min,
            stats.h_ref_min, stats.h_obs_min, stats.violation_s,
            record.cross_track, math.hypot(x[0] - p_ref[0], x[1] - p_ref[1]),
            info.solve_ms, info.status, int(info.feasible), info.slack, info.slack_applied, info.correction,
            " ".join(info.active),
            record.raw.get("phase", "taxi"),  # pushback | hold | taxi (taxitest.pushback)
            stats.robustness_min,
            info.iterations,
        ]
        raw = record.raw
        row += [raw.get(k, "") for k in self._raw_keys]
        finite = math.isfinite
        cells = [("%.9g" % v if finite(v) else "") if isinstance(v, float) else _fmt(v) for v in row]  # _fmt inlined
        line = _csv_line(cells, self._line, self._writer).encode("utf-8", "replace")
        self._keep(cells)
        self._pending.append(line)
        self._pending_bytes += len(line)
        self.rows += 1
        if self._pending_bytes >= FLUSH_BYTES or time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def _open(self, record: StepRecord):
        self._raw_keys = sorted(k for k, v in record.raw.items()
                                if isinstance(v, (int, float, str, bool)) and k != "phase")
        self._header = list(BASE_COLUMNS) + [f"raw_{k}" for k in self._raw_keys]
        for name in self._header:
            numeric = name not in TEXT_COLUMNS and not isinstance(record.raw.get(name[4:]), str)
            self._values[name] = array("d") if numeric else []
        self._columns = list(self._values.values())
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        self._line.seek(0)
        self._line.truncate()
        self._writer.writerow(self._header)
        self._write_all([self._line.getvalue().encode("utf-8")], count_rows=False)

    def _keep(self, cells: list[str]):
        """Keep a row's values as written: numbers parsed back from their cells, text as it is. Rows wait as
        cells and are parsed PARSE_ROWS at a time, column by column (_parse)."""
        self._unparsed.append(cells)
        if len(self._unparsed) >= PARSE_ROWS:
            self._parse()

    def _parse(self):
        """The waiting rows' cells into the columns: a numeric column's cells in one map(float) when none is empty
        (an empty cell is NaN); else, and for a raw value that turns out to be text, cell by cell, the column
        kept as text from that cell on (its earlier numbers written as cells again, _fmt)."""
        rows, self._unparsed = self._unparsed, []
        if not rows:
            return
        nan = math.nan
        for i, cells in enumerate(zip(*rows)):
            column = self._columns[i]
            if type(column) is list:
                column.extend(cells)
                continue
            if "" not in cells:
                try:
                    column.extend(list(map(float, cells)))
                    continue
                except ValueError:
                    pass
            for k, cell in enumerate(cells):
                try:
                    column.append(float(cell) if cell else nan)
                except ValueError:  # text from here: this column's cells as they are
                    name = self._header[i]
                    self._values[name] = self._columns[i] = [_fmt(v) for v in column] + list(cells[k:])
                    break

    def flush(self):
        """Write the waiting rows; on an OS error the file keeps every whole row written before it."""
        self._last_flush = time.monotonic()
        if self._pending and self._fd is not None:
            pending, self._pending, self._pending_bytes = self._pending, [], 0
            self._write_all(pending, count_rows=True)

    def _write_all(self, lines: list[bytes], count_rows: bool):
        data = b"".join(lines)
        done = 0
        try:
            while done < len(data):
                done += os.write(self._fd, data[done:])
        except OSError as exc:
            whole, kept = 0, 0
            for line in lines:
                if whole + len(line) > done:
                    break
                whole += len(line)
                kept += 1
            size = os.lseek(self._fd, 0, os.SEEK_CUR) - done + whole
            try:
                os.ftruncate(self._fd, size)  # cut a partial row; freeing space works on a full disk
                os.lseek(self._fd, size, os.SEEK_SET)
            except OSError:
                pass
            if count_rows:
                self.rows_written += kept
            self._drop_unwritten()
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        if count_rows:
            self.rows_written += len(lines)

    def _drop_unwritten(self):
        """After a failed write, the kept values are cut to the rows that are in the file."""
        self._parse()
        for column in self._values.values():
            del column[self.rows_written:]
        self._pending, self._pending_bytes = [], 0

    def columns(self) -> dict[str, list]:
        """The rows in the file as columns, as read_log() would read them (numbers as floats, empty as NaN)."""
        self._parse()
        out = {}
        for name, column in self._values.items():
            values = list(column[: self.rows_written])
            if not isinstance(column, array) and name not in TEXT_COLUMNS:
                try:
                    values = [float(v) if v != "" else math.nan for v in values]
                except ValueError:
                    pass
            out[name] = values
        return out

    def close(self):
        """Write what waits and close the file (raises OSError naming the file when the write fails)."""
        if self._fd is None:
            return
        try:
            self.flush()
        finally:
            os.close(self._fd)
            self._fd = None


def _csv_line(cells: list[str], buffer: io.StringIO, writer) -> str:
    """The row as csv.writer (writing into buffer) writes it; joined directly when no cell has a character that
    could make it quote one (a comma, a quote, a line break)."""
    text = ",".join(cells)
    if text.count(",") == len(cells) - 1 and '"' not in text and "\n" not in text and "\r" not in text:
        return text + "\n"
    buffer.seek(0)
    buffer.truncate()
    writer.writerow(cells)
    return buffer.getvalue()


def _floats(values):
    """A float64 array's values as Python floats (the same values, cheaper to read one by one); else as given."""
    if type(values) is np.ndarray and values.dtype == np.float64:
        return values.tolist()
    return values


def _fmt(v) -> str:
    """A cell: floats with 9 significant digits, a value that is not finite as an empty cell. ("%.9g" % v is
    f"{v:.9g}": the same float formatting, called with less overhead.)"""
    if isinstance(v, float):
        return "%.9g" % v if math.isfinite(v) else ""
    return "" if v is None else str(v)


def read_log(path: Path) -> dict[str, list]:
    """log.csv as columns; numbers as floats, empty cells as NaN, text columns as strings."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return {}
        rows = list(reader)
    columns: dict[str, list] = {}
    for i, name in enumerate(header):
        values = [r[i] if i < len(r) else "" for r in rows]
        try:
            columns[name] = [float(v) if v != "" else math.nan for v in values]
        except ValueError:
            columns[name] = values
    return columns
