"""A sink that does its work in a child process, off the control loop's hot path.

The wrapped sink (e.g. a TelemetrySink, its links and tlog already opened and checked in this process,
so bad URLs stay one-line errors here) is inherited by a forked child. Each update sends a compact
copy of the record down a pipe; the child rebuilds it and calls the real sink in the same order, so
what is streamed and recorded is exactly what the sink would send in-process. A full pipe blocks the
sender (back-pressure), so nothing is dropped. The run pays a struct pack per control step instead of
building, packing and sending MAVLink messages. Records go down the pipe in batches (one write per
BATCH_RECORDS records or BATCH_S of wall time, whichever comes first, and on close), because every write
wakes the child, which then works with cold caches: per record that costs more than the record's own
work. A control step that comes PACED_GAP_S or more after the one before (a paced run, --realtime, or a
slow one) is sent at once, so a ground station watching in real time sees no delay; only a run far
faster than real time is batched. A sink with update_many(records)
(TelemetrySink) gets each batch in one call: it reads the ground stations' requests and writes its
datagrams once per batch instead of once per record.

Signals: the child ignores SIGINT and SIGTERM. A Ctrl-C in a terminal goes to the whole process group;
the run handles it (it stops, keeps its log and closes its sinks), and the child ends when the run
closes the pipe, or when the run's process is gone (the pipe's end of file), after closing its links
and tlog. So an interrupted run prints no traceback of the child and loses no telemetry it sent.
"""

from __future__ import annotations

import multiprocessing
import signal
import struct
import sys
import time

import numpy as np

from taxitest.interfaces import ControlInfo, RunInfo, StepRecord

JOIN_TIMEOUT_S = 30.0  # [s] how long close() waits for the child to drain the pipe
CHILD_IGNORES = (signal.SIGINT, signal.SIGTERM)
# t, x (6), u (2), p_ref (2), θ_ref, h_ref, h_obs_min, cross-track, solve_ms, throttle, the status text's
# length [bytes]; then the status text (UTF-8)
RECORD = struct.Struct("<17dH")
BATCH_RECORDS = 256  # records per pipe write at most
BATCH_S = 0.1  # [s] of wall time a record waits for its batch at most (while the run goes on)
PACED_GAP_S = 0.005  # [s] a control step that comes this long after the one before is sent at once


class BackgroundSink:
    def __init__(self, sink):
        self._sink = sink
        self._writer = None
        self._process = None
        self._batch: list[bytes] = []
        self._sent_at = 0.0  # [s] perf_counter of the last pipe write
        self._updated_at = 0.0  # [s] perf_counter of the last update

    def start(self, info: RunInfo) -> None:
        context = multiprocessing.get_context("fork")
        reader, writer = context.Pipe(duplex=False)
        self._process = context.Process(target=_serve, args=(self._sink, info, reader, writer), daemon=True)
        # blocked across the fork, so no signal reaches the child before it ignores them
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, CHILD_IGNORES)
        try:
            self._process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        reader.close()
        self._writer = writer
        self._sent_at = self._updated_at = time.perf_counter()

    def update(self, record: StepRecord) -> None:
        if self._writer is None:
            return
        self._batch.append(pack_record(record))
        now = time.perf_counter()
        paced, self._updated_at = now - self._updated_at >= PACED_GAP_S, now
        if paced or len(self._batch) >= BATCH_RECORDS or now - self._sent_at >= BATCH_S:
            self._send_batch(now)

    def _send_batch(self, now: float) -> None:
        batch, self._batch = b"".join(self._batch), []
        self._sent_at = now
        if not batch or self._writer is None:
            return
        try:
            self._writer.send_bytes(batch)
        except OSError:  # the child is gone: the run goes on without telemetry
            print("taxitest: the telemetry process has stopped; the run goes on without it", file=sys.stderr)
            self._writer = None

    def close(self) -> None:
        if self._process is None:  # never started (the run failed to build): close the sink here
            self._sink.close()
            return
        self._send_batch(time.perf_counter())
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.send_bytes(b"")  # end of the run
        except OSError:
            pass
        finally:
            writer.close()  # the child's end of file, however this ends
        self._process.join(JOIN_TIMEOUT_S)
        if self._process.is_alive():
            print("taxitest: the telemetry process did not finish; stopping it", file=sys.stderr)
            self._process.kill()  # it ignores SIGTERM
            self._process.join(1.0)


def _serve(sink, info: RunInfo, reader, writer) -> None:
    """The child: replay every record into the real sink, then close it. After a failure it keeps
    draining the pipe, so the run that feeds it never blocks."""
    for signum in CHILD_IGNORES:
        signal.signal(signum, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, CHILD_IGNORES)
    writer.close()
    working = True
    update_many = getattr(sink, "update_many", None)
    try:
        sink.start(info)
    except Exception as exc:  # noqa: BLE001
        working = _failed(exc)
    while True:
        try:
            data = reader.recv_bytes()
        except EOFError:
            break  # the run ended without close(): still close the sink below
        if not data:
            break
        if not working:
            continue
        try:
            records = unpack_records(data)
            if update_many is not None:
                update_many(records)
            else:
                for record in records:
                    sink.update(record)
        except Exception as exc:  # noqa: BLE001 - a broken link must not stop the run that feeds it
            working = _failed(exc)
    try:
        sink.close()
    except Exception as exc:  # noqa: BLE001
        _failed(exc)


def pack_record(record: StepRecord) -> bytes:
    """The fields a sink is given, as RECORD bytes followed by the status text."""
    info, x, u, p_ref = record.info, record.x, record.u, record.p_ref
    throttle = float(record.raw.get("throttle", 0.0)) if record.raw else 0.0
    status = info.status.encode()[:65535]
    return RECORD.pack(record.t, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1], p_ref[0], p_ref[1],
                       record.theta_ref, record.h_ref, record.h_obs_min, record.cross_track, info.solve_ms, throttle,
                       len(status)) + status


def unpack_records(data: bytes) -> list[StepRecord]:
    """The StepRecords of one batch (pack_record's bytes, one after another)."""
    records, offset, size = [], 0, RECORD.size
    while offset < len(data):
        v = RECORD.unpack_from(data, offset)
        end = offset + size + v[17]
        status = data[offset + size:end].decode(errors="replace")
        vectors = np.array(v[1:11])
        records.append(StepRecord(
            t=v[0], x=vectors[0:6], u=vectors[6:8], p_ref=vectors[8:10], theta_ref=v[11], h_ref=v[12],
            h_obs_min=v[13], cross_track=v[14], info=ControlInfo(status=status, solve_ms=v[15]),
            raw={"throttle": v[16]},
        ))
        offset = end
    return records


def _failed(exc: Exception) -> bool:
    print(f"taxitest: telemetry stopped: {type(exc).__name__}: {exc}", file=sys.stderr)
    return False
