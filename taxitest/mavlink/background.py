"""A sink that does its work in a child process, off the control loop's hot path.

The wrapped sink (e.g. a TelemetrySink, its links and tlog already opened and checked in this process,
so bad URLs stay one-line errors here) is inherited by a forked child. Each update sends a compact
copy of the record down a pipe; the child rebuilds it and calls the real sink in the same order, so
what is streamed and recorded is exactly what the sink would send in-process. A full pipe blocks the
sender (back-pressure), so nothing is dropped. The run pays a pickle and a pipe write per control step
instead of building, packing and sending MAVLink messages; on a 2-core machine the child runs beside it.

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

import numpy as np

from taxitest.interfaces import ControlInfo, RunInfo, StepRecord

JOIN_TIMEOUT_S = 30.0  # [s] how long close() waits for the child to drain the pipe
CHILD_IGNORES = (signal.SIGINT, signal.SIGTERM)
# t, x (6), u (2), p_ref (2), θ_ref, h_ref, h_obs_min, cross-track, solve_ms, throttle; then the status text
RECORD = struct.Struct("<17d")


class BackgroundSink:
    def __init__(self, sink):
        self._sink = sink
        self._writer = None
        self._process = None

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

    def update(self, record: StepRecord) -> None:
        if self._writer is None:
            return
        info, x = record.info, record.x
        throttle = float(record.raw.get("throttle", 0.0)) if record.raw else 0.0
        try:
            self._writer.send_bytes(RECORD.pack(
                record.t, x[0], x[1], x[2], x[3], x[4], x[5], record.u[0], record.u[1], record.p_ref[0],
                record.p_ref[1], record.theta_ref, record.h_ref, record.h_obs_min, record.cross_track,
                info.solve_ms, throttle) + info.status.encode())
        except OSError:  # the child is gone: the run goes on without telemetry
            print("taxitest: the telemetry process has stopped; the run goes on without it", file=sys.stderr)
            self._writer = None

    def close(self) -> None:
        if self._process is None:  # never started (the run failed to build): close the sink here
            self._sink.close()
            return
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
        v = RECORD.unpack_from(data)
        try:
            sink.update(StepRecord(
                t=v[0], x=np.array(v[1:7]), u=np.array(v[7:9]), p_ref=np.array(v[9:11]), theta_ref=v[11],
                h_ref=v[12], h_obs_min=v[13], cross_track=v[14],
                info=ControlInfo(status=data[RECORD.size:].decode(), solve_ms=v[15]), raw={"throttle": v[16]},
            ))
        except Exception as exc:  # noqa: BLE001 - a broken link must not stop the run that feeds it
            working = _failed(exc)
    try:
        sink.close()
    except Exception as exc:  # noqa: BLE001
        _failed(exc)


def _failed(exc: Exception) -> bool:
    print(f"taxitest: telemetry stopped: {type(exc).__name__}: {exc}", file=sys.stderr)
    return False
