"""The telemetry sink: streams a run to ground stations over MAVLink and/or records it to a tlog.

Every message is scheduled by SIMULATED time, so the same run always emits the same stream
(a message with rate f [Hz] goes out on the first control step of each slot [k/f, (k+1)/f)).
The sink works in the run's own process, and the messages it streams are packed without pymavlink
objects (layouts.py).

Steps are batched: update() copies what the stream needs of a step (Step), and the steps taken since the
last batch are streamed together, the ground stations' requests read before them (without blocking) and
answered in the batch. Streaming a batch in one go keeps the interpreter's caches warm; streaming each step
between two control steps would cost several times as much. A batch goes out after BATCH_S of wall time
since the last one and on close; a paced run (--realtime: paced=True) streams every step at once, so a
ground station watching in real time sees no delay. (The wall time between two steps cannot tell a paced
run from a fast one on a loaded machine, where a fast run's steps come several ms apart.) A link's packets
go out as one write of up to DATAGRAM_BYTES (one UDP datagram holding several MAVLink packets, as PX4 does;
pymavlink, MAVProxy and QGroundControl parse datagrams as byte streams), and the tlog's buffer is flushed
with them. Sending never feeds back into the run: a failure (a full disk under the tlog) stops the
telemetry with one line on stderr and the run goes on. The packets are the ones conn.mav.send would make,
with the same sequence numbers and signatures; only the number of system calls differs.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from taxitest.errors import InputError
from taxitest.interfaces import RunInfo, StepRecord
from taxitest.interrupts import deferred
from taxitest.mavlink import framing, layouts, link, messages
from taxitest.mavlink.layouts import Fields
from taxitest.mavlink.mission import mission_item, route_points
from taxitest.mavlink.tlog import TlogWriter
from taxitest.mavlink.urls import check_link

# Default stream rates [Hz] in simulated time; the control step rate caps what is reachable.
DEFAULT_RATES: dict[str, float] = {  # [Hz] of simulated time; the low ends of what ground stations want
    "HEARTBEAT": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "ATTITUDE": 10.0,  # QGroundControl takes the heading from here
    "VFR_HUD": 4.0,
    "GPS_RAW_INT": 1.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "HOME_POSITION": 0.5,
    "NAMED_VALUE_FLOAT": 1.0,  # each of h_ref, h_obs_min, xtrack, solve_ms
}

DATAGRAM_BYTES = 1200  # flush a link's batch before it grows past this (below a 1500-byte MTU) [bytes]
BATCH_S = 0.1  # [s] of wall time a step waits for its batch at most (while the run goes on)
STATE_BUILDERS = {  # the streams built from the vehicle state
    "GLOBAL_POSITION_INT": messages.global_position_int,
    "ATTITUDE": messages.attitude,
    "VFR_HUD": messages.vfr_hud,
    "GPS_RAW_INT": messages.gps_raw_int,
}
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_GET_HOME_POSITION = 410
HOME_POSITION_ID = 242


def resolve_rates(overrides: dict[str, float] | None) -> dict[str, float]:
    """DEFAULT_RATES with overrides applied; unknown names or negative rates are an InputError."""
    rates = dict(DEFAULT_RATES)
    for name, hz in (overrides or {}).items():
        key = name.upper()
        if key not in rates:
            raise InputError(f"--mavlink-rate {name}: unknown message; expected one of {', '.join(rates)}")
        if not (isinstance(hz, (int, float)) and math.isfinite(hz) and hz >= 0):
            raise InputError(f"--mavlink-rate {name}={hz}: expected a rate >= 0 [Hz]")
        rates[key] = float(hz)
    return rates


class RateSchedule:
    """Decides, from simulated time alone, whether a stream is due (deterministic decimation)."""

    def __init__(self, rates: dict[str, float]):
        self.rates = dict(rates)
        self._last_slot: dict[str, int] = {}
        self._streams = tuple((name, hz) for name, hz in self.rates.items() if hz > 0.0)

    def due(self, name: str, t: float) -> bool:
        hz = self.rates.get(name, 0.0)
        if hz <= 0.0:
            return False
        slot = math.floor(t * hz + 1e-9)
        if self._last_slot.get(name) == slot:
            return False
        self._last_slot[name] = slot
        return True

    def due_now(self, t: float) -> list[str]:
        """The names due at t: what due(name, t) for every name would say, in one call (once per control step)."""
        names, last = [], self._last_slot
        for name, hz in self._streams:
            slot = math.floor(t * hz + 1e-9)
            if last.get(name) != slot:
                last[name] = slot
                names.append(name)
        return names



def close_links(links, tlog) -> None:
    """Close a sink's MAVLink connections (an OS error on one does not keep the others open) and its tlog."""
    for conn in links:
        try:
            conn.close()
        except OSError:
            pass
    if tlog is not None:
        tlog.close()


class Step(NamedTuple):
    """What the stream needs of a control step, copied when the step is taken (it is streamed later)."""

    t: float  # [s] simulated time
    x: list[float]  # [p_x, p_y, v_x, v_y, θ, ω]
    throttle: float
    h_ref: float
    h_obs_min: float
    cross_track: float  # [m]
    solve_ms: float | None

    @classmethod
    def of(cls, record: StepRecord) -> Step:
        throttle = float(record.raw.get("throttle", 0.0)) if record.raw else 0.0
        x = record.x[:6]
        return cls(float(record.t), x.tolist() if isinstance(x, np.ndarray) else list(x), throttle, record.h_ref,
                   record.h_obs_min, record.cross_track, record.info.solve_ms)


class TelemetrySink:
    """A Sink streaming to open pymavlink links and/or a TlogWriter (both optional).

    paced: the run keeps to the wall clock (--realtime): every step is streamed at once, not in batches.
    shared: the links and tlog belong to an owner that several sinks (several systems on the same links,
    e.g. traffic) share: this sink packs with its own system id and sequence numbers on every link, leaves
    reading the links to the owner (which hands it requests through answer()) and closing them too; it
    streams every step at once, as the owner interleaves the systems' packets."""

    def __init__(self, links: list, tlog: TlogWriter | None, *, system_id: int = 1, component_id: int = 1,
                 rates: dict[str, float] | None = None, paced: bool = False, shared: bool = False):
        self.links = list(links)
        self.tlog = tlog
        self.paced = paced
        self.shared = shared
        self.system_id = system_id
        self.component_id = component_id
        self.schedule = RateSchedule(resolve_rates(rates))
        # per link: the packer (sequence numbers, ids, signing) that conn.mav.send would use
        self._packers = [_own_encoder(conn, system_id, component_id) if shared else conn.mav for conn in self.links]
        self._numbering = layouts.Numbering(system_id, component_id)  # the tlog's packer when there is no link
        self._info: RunInfo | None = None
        self._home: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._points: list[tuple[float, float]] = []
        self._t = 0.0
        self._batches: list[list[bytes]] = [[] for _ in self.links]  # per link: packets not yet written
        self._batch_bytes = [0 for _ in self.links]  # per link: their total length [bytes]
        self._pending: list[Step] = []  # steps taken since the last batch
        self._flushed_at = 0.0  # [s] perf_counter of the last batch
        self._working = True
        self.params = {
            "TT_SYSID": float(system_id),
            "TT_COMPID": float(component_id),
            "TT_RATE_POS": self.schedule.rates["GLOBAL_POSITION_INT"],
            "TT_RATE_ATT": self.schedule.rates["ATTITUDE"],
            "TT_RATE_HUD": self.schedule.rates["VFR_HUD"],
            "TT_RATE_GPS": self.schedule.rates["GPS_RAW_INT"],
        }
        self.sent = 0  # messages sent (counting each link once)
        self.bad_packets = 0  # malformed packets received from ground stations

    @property
    def ml(self):
        """pymavlink's dialect module: only requests, their answers and messages built elsewhere need it."""
        return link.dialect()

    # -- Sink ---------------------------------------------------------------------------------
    def start(self, info: RunInfo) -> None:
        self._info = info
        lat, lon = info.frame.to_geodetic(info.start.x, info.start.y)
        self._home = (float(lat), float(lon), float(info.elevation_m))
        self._points = route_points(info.frame, info.route_xy)
        try:
            self._emit(messages.statustext(f"taxitest run {info.name}"), 0.0)
            self._flush(time.perf_counter())
        except Exception as exc:  # noqa: BLE001 - a broken link or a full disk must not stop the run
            self._stop(exc)

    def update(self, record: StepRecord) -> None:
        """Take one control step; it is streamed now in a paced run, else with its batch."""
        if self._info is None:
            raise RuntimeError("TelemetrySink.update before start")
        if not self._working:
            return
        try:
            if self.shared:  # the owner interleaves other systems' packets: stream each step at once
                self._stream(Step.of(record), None)
                self._flush(time.perf_counter())
                return
            self._pending.append(Step.of(record))
            now = time.perf_counter()
            if self.paced or now - self._flushed_at >= BATCH_S:
                with deferred():  # Ctrl-C and SIGTERM wait for the batch: none of its steps is lost or cut short
                    self._send_pending(now)
        except Exception as exc:  # noqa: BLE001 - a broken link or a full disk must not stop the run
            self._stop(exc)

    def _send_pending(self, now: float) -> None:
        """Read the ground stations' requests, stream the steps taken since the last batch, write it all."""
        self._answer_requests()
        pending, self._pending = self._pending, []
        lat, lon = self._info.frame.to_geodetic(np.array([step.x[0] for step in pending]),
                                                np.array([step.x[1] for step in pending]))
        for step, geodetic in zip(pending, zip(lat.tolist(), lon.tolist())):
            self._stream(step, geodetic)
        self._flush(now)

    def _stream(self, step: Step, geodetic: tuple[float, float] | None) -> None:
        """Queue the messages that are due at the step's simulated time; geodetic: its (lat, lon) [deg], if known."""
        self._t = t = step.t
        due = self.schedule.due_now(t)
        if not due:
            return
        emit = self._emit
        if "HEARTBEAT" in due:
            emit(messages.heartbeat(), t)
        if "SYS_STATUS" in due:
            emit(messages.sys_status(), t)
        if "EXTENDED_SYS_STATE" in due:
            emit(messages.extended_sys_state(), t)
        if "HOME_POSITION" in due:
            emit(self._home_message(), t)
        state = None
        for name, build in STATE_BUILDERS.items():
            if name in due:
                if state is None:
                    state = messages.vehicle_state(t, step.x, self._info.frame, self._info.elevation_m,
                                                   throttle=step.throttle, geodetic=geodetic)
                emit(build(state), t)
        if "NAMED_VALUE_FLOAT" in due:
            for name, value in (("h_ref", step.h_ref), ("h_obs_min", step.h_obs_min), ("xtrack", step.cross_track),
                                ("solve_ms", step.solve_ms)):
                if value is not None and math.isfinite(value):
                    emit(messages.named_value_float(t, name, value), t)

    def close(self) -> None:
        """Stream the steps still pending and the closing STATUSTEXT, then close the links and the tlog; Ctrl-C
        and SIGTERM wait for it (interrupts.deferred)."""
        with deferred():
            self._close()

    def _close(self) -> None:
        try:
            if self._info is not None and self._working:
                if self._pending:
                    self._send_pending(time.perf_counter())
                self._emit(messages.statustext(f"taxitest run {self._info.name} finished"), self._t)
                self._flush(time.perf_counter())
        except Exception as exc:  # noqa: BLE001
            self._stop(exc)
        if self.shared:  # the owner closes what it shares
            return
        try:
            close_links(self.links, self.tlog)
        except OSError as exc:  # the tlog's last write
            self._stop(exc)
        self.links = []

    def emit(self, msg, t: float) -> None:
        """Send a message built elsewhere (e.g. ADSB_VEHICLE traffic) from this system, at once."""
        self._emit(msg, t)
        self._flush(time.perf_counter())

    def answer(self, conn, msg, t: float) -> None:
        """Answer a request that the owner of shared links read (requests for other systems are ignored)."""
        self._t = max(self._t, float(t))
        self._answer(conn, msg)
        self._flush(time.perf_counter())

    def _stop(self, exc: Exception) -> None:
        if self._working:
            print(f"taxitest: telemetry stopped: {type(exc).__name__}: {exc}", file=sys.stderr)
        self._working = False

    # -- sending -------------------------------------------------------------------------------
    def _emit(self, msg, t: float, to=None) -> None:
        """Queue msg (layouts.Fields or a pymavlink message) for every link (or only for `to`) and record it
        in the tlog."""
        packet = None
        for index, conn in enumerate(self.links):
            if to is None or conn is to:
                mav = self._packers[index]  # packed as conn.mav.send would: its sequence number and signing
                packet = self._pack(msg, mav)
                mav.seq = (mav.seq + 1) % 256
                mav.total_packets_sent += 1
                mav.total_bytes_sent += len(packet)
                self._queue(index, conn, packet)
        if self.tlog is not None:
            # the bytes just packed for a link (packing costs more than anything else here)
            if packet is None:  # no link: pack with the tlog's own numbering
                packet = self._pack(msg, self._numbering)
                self._numbering.seq = (self._numbering.seq + 1) % 256
            self.tlog.write(t, packet)
        self.sent += 1

    def _pack(self, msg, mav) -> bytes:
        return layouts.pack(msg, mav) if type(msg) is Fields else framing.pack(self.ml, msg, mav)

    def _queue(self, index: int, conn, packet: bytes) -> None:
        """Add a packet to the link's batch, writing the batch first if the packet would not fit in it."""
        if self._batch_bytes[index] + len(packet) > DATAGRAM_BYTES:
            self._write(index, conn)
        self._batches[index].append(packet)
        self._batch_bytes[index] += len(packet)

    def _flush(self, now: float) -> None:
        """Write every link's batch and the tlog's buffer; now [s]: perf_counter."""
        for index, conn in enumerate(self.links):
            self._write(index, conn)
        if self.tlog is not None:
            self.tlog.flush()
        self._flushed_at = now

    def _write(self, index: int, conn) -> None:
        """One write of the link's batch; a vanished peer or a full socket is not an error for a stream."""
        batch = self._batches[index]
        if batch:
            self._batches[index], self._batch_bytes[index] = [], 0
            try:
                conn.write(b"".join(batch))
            except OSError:
                pass

    def _home_message(self) -> Fields:
        lat, lon, alt = self._home
        return messages.home_position(lat, lon, alt, self._t)

    # -- answering ground stations --------------------------------------------------------------
    def _answer_requests(self) -> None:
        for conn in self.links:
            received, bad = link.receive(conn, limit=50)
            self.bad_packets += bad
            for msg in received:
                self._answer(conn, msg)

    def _for_us(self, msg) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.system_id)

    def _answer(self, conn, msg) -> None:
        ml, kind, t = self.ml, msg.get_type(), self._t
        if not self._for_us(msg):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "PARAM_REQUEST_LIST":
            for index in range(len(self.params)):
                self._emit(self._param_value(index), t, conn)
        elif kind in ("PARAM_REQUEST_READ", "PARAM_SET"):
            index = self._param_index(msg)
            if index is not None:
                self._emit(self._param_value(index), t, conn)  # read-only: PARAM_SET gets the current value
        elif kind == "MISSION_REQUEST_LIST":
            count = len(self._points) if getattr(msg, "mission_type", 0) == ml.MAV_MISSION_TYPE_MISSION else 0
            mission_type = getattr(msg, "mission_type", 0)
            self._emit(ml.MAVLink_mission_count_message(*src, count, mission_type), t, conn)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if 0 <= msg.seq < len(self._points) and getattr(msg, "mission_type", 0) == ml.MAV_MISSION_TYPE_MISSION:
                item = mission_item(ml, self._points, msg.seq, self._home[2], *src)
                self._emit(item, t, conn)
            else:
                ack = ml.MAVLink_mission_ack_message(*src, ml.MAV_MISSION_INVALID_SEQUENCE,
                                                     getattr(msg, "mission_type", 0))
                self._emit(ack, t, conn)
        elif kind in ("MISSION_COUNT", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT"):
            ack = ml.MAVLink_mission_ack_message(*src, ml.MAV_MISSION_DENIED, getattr(msg, "mission_type", 0))
            self._emit(ack, t, conn)
        elif kind == "COMMAND_LONG":
            self._answer_command(conn, msg, src)

    def _answer_command(self, conn, msg, src) -> None:
        ml, t = self.ml, self._t
        wants_home = msg.command == MAV_CMD_GET_HOME_POSITION or (
            msg.command == MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == HOME_POSITION_ID
        )
        result = ml.MAV_RESULT_ACCEPTED if wants_home else ml.MAV_RESULT_UNSUPPORTED
        self._emit(ml.MAVLink_command_ack_message(msg.command, result, 0, 0, *src), t, conn)
        if wants_home:
            self._emit(self._home_message(), t, conn)

    def _param_index(self, msg) -> int | None:
        names = list(self.params)
        index = getattr(msg, "param_index", -1)
        if 0 <= index < len(names):
            return index
        name = msg.param_id.decode("ascii", "replace") if isinstance(msg.param_id, bytes) else msg.param_id
        name = name.rstrip("\x00")
        return names.index(name) if name in names else None

    def _param_value(self, index: int):
        name = list(self.params)[index]
        return self.ml.MAVLink_param_value_message(
            name.encode("ascii"), self.params[name], self.ml.MAV_PARAM_TYPE_REAL32, len(self.params), index
        )


def check_sink_options(mavlink_urls: list[str], *, system_id: int = 1, component_id: int = 1,
                       rates: dict[str, float] | None = None, allow_remote: bool = False) -> None:
    """The ids, the rates and every URL's loopback guard (urls.check_link), checked before any link is opened."""
    if not 1 <= system_id <= 255:
        raise InputError(f"--mavlink-sysid {system_id}: expected 1..255")
    if not 0 <= component_id <= 255:
        raise InputError(f"--mavlink-compid {component_id}: expected 0..255 (ground stations expect 1)")
    resolve_rates(rates)
    for url in mavlink_urls:
        check_link(url, allow_remote)


def _own_encoder(conn, system_id: int, component_id: int):
    """A packer for this system on a link another system also uses: its own sequence numbers, the link's signing."""
    mav = link.encoder(system_id, component_id)
    mav.signing = conn.mav.signing
    return mav


def make_sinks(mavlink_urls: list[str], tlog_path: Path | None, *, system_id: int = 1, component_id: int = 1,
               rates: dict[str, float] | None = None, allow_remote: bool = False, paced: bool = False) -> list:
    """The sinks for `taxitest run --mavlink URL... --tlog FILE`: one TelemetrySink, or none when both are absent.
    Every URL must pass the loopback guard (urls.check_link) unless allow_remote; paced: --realtime."""
    if not mavlink_urls and tlog_path is None:
        return []
    check_sink_options(mavlink_urls, system_id=system_id, component_id=component_id, rates=rates,
                       allow_remote=allow_remote)
    links = [link.open_link(url, system_id, component_id, allow_remote=allow_remote) for url in mavlink_urls]
    tlog = TlogWriter(Path(tlog_path)) if tlog_path is not None else None
    return [TelemetrySink(links, tlog, system_id=system_id, component_id=component_id, rates=rates, paced=paced)]
