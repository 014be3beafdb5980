"""MAVLink for traffic: every aircraft is its own system on the same links, and the ego reports the others as
ADSB_VEHICLE traffic.

One TelemetrySink per aircraft (system ids base, base + 1, … in scenario order, the ego first) shares the
links and the tlog (TelemetrySink(shared=True): each packs with its own system id and sequence numbers).
The links are read once per update here and every request is handed to every system, which answers those
addressed to it (or to all). From the ego's system, ADSB_VEHICLE messages describe every other aircraft and
ground vehicle at ADSB_RATE_HZ of simulated time (flagged simulated; ICAO addresses ADSB_ICAO_BASE + index),
so a ground station that shows ADS-B traffic (QGroundControl, MAVProxy's adsb module) draws them too.
Everything runs in the run's process (a few hundred messages per simulated second in all).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from taxitest.errors import InputError
from taxitest.interfaces import RunInfo, StepRecord
from taxitest.mavlink import link, messages
from taxitest.mavlink.telemetry import RateSchedule, TelemetrySink, close_links, resolve_rates
from taxitest.mavlink.tlog import TlogWriter

ADSB_RATE_HZ = 2.0
ADSB_ICAO_BASE = 0xF10000  # a block of made-up addresses; the messages carry ADSB_FLAGS_SIMULATED
LIGHT_WINGSPAN_M = 15.0  # below: ADSB_EMITTER_TYPE_LIGHT, else LARGE


def adsb_vehicle(ml, icao: int, callsign: str, state: messages.VehicleState, emitter_type: int, tslc: int = 0):
    """An ADSB_VEHICLE message for a vehicle on the ground (geometric altitude, no vertical speed)."""
    flags = (ml.ADSB_FLAGS_VALID_COORDS | ml.ADSB_FLAGS_VALID_ALTITUDE | ml.ADSB_FLAGS_VALID_HEADING
             | ml.ADSB_FLAGS_VALID_VELOCITY | ml.ADSB_FLAGS_VALID_CALLSIGN | ml.ADSB_FLAGS_SIMULATED)
    heading = messages.centidegrees(math.degrees(state.yaw))
    name = callsign.encode("ascii", "replace")[:8]
    return ml.MAVLink_adsb_vehicle_message(
        int(icao) & 0xFFFFFFFF, messages.deg_e7(state.lat), messages.deg_e7(state.lon),
        ml.ADSB_ALTITUDE_TYPE_GEOMETRIC, messages.mm(state.alt), heading,
        messages.uint16(state.ground_speed * 100.0), 0, name, int(emitter_type), min(max(int(tslc), 0), 255), flags, 0)


def check_system_ids(base_system_id: int, count: int) -> None:
    """The system ids base, base + 1, … of count aircraft must all be valid MAVLink ids (1..255)."""
    last = base_system_id + count - 1
    if not 1 <= base_system_id or last > 255:
        raise InputError(f"--mavlink-sysid {base_system_id}: {count} aircraft need system ids "
                         f"{base_system_id}..{last}; expected them within 1..255")


class TrafficTelemetry:
    """The MAVLink side of a traffic run. aircraft: names in scenario order (the ego first) with their
    wingspans [m]; vehicles: ground vehicle names. channel(name) is the Sink an aircraft's stack uses;
    observe(name, t, x) reports a ground vehicle's state; close() closes the links and the tlog once."""

    def __init__(self, links: list, tlog: TlogWriter | None, aircraft: list[tuple[str, float]], vehicles: list[str],
                 *, base_system_id: int = 1, component_id: int = 1, rates: dict[str, float] | None = None):
        check_system_ids(base_system_id, len(aircraft))
        self.ml = link.dialect()
        self.links = list(links)
        self.tlog = tlog
        self.sinks = {name: TelemetrySink(self.links, tlog, system_id=base_system_id + i, component_id=component_id,
                                          rates=rates, shared=True)
                      for i, (name, _) in enumerate(aircraft)}
        self.ego = aircraft[0][0]
        ml = self.ml
        self._emitter = {name: (ml.ADSB_EMITTER_TYPE_LIGHT if span < LIGHT_WINGSPAN_M else ml.ADSB_EMITTER_TYPE_LARGE)
                         for name, span in aircraft}
        self._emitter |= {name: ml.ADSB_EMITTER_TYPE_SERVICE_SURFACE for name in vehicles}
        self._icao = {name: ADSB_ICAO_BASE + i for i, name in enumerate([a for a, _ in aircraft] + list(vehicles))}
        self._latest: dict[str, tuple[float, object]] = {}  # name -> (t, x) of its latest state
        self._info: RunInfo | None = None
        self._adsb = RateSchedule({"ADSB_VEHICLE": ADSB_RATE_HZ})
        self.bad_packets = 0

    def channel(self, name: str) -> "_Channel":
        return _Channel(self, name)

    def observe(self, name: str, t: float, x) -> None:
        """The latest state [p, v, θ, ω] of a vehicle that is no MAVLink system (a ground vehicle)."""
        self._latest[name] = (float(t), x)

    def _start(self, name: str, info: RunInfo) -> None:
        if name == self.ego:
            self._info = info
        else:  # reported where it stands until its first step (an aircraft waiting for its start time)
            p = info.start
            self._latest[name] = (None, np.array([p.x, p.y, 0.0, 0.0, p.theta, 0.0]))
        self.sinks[name].start(info)

    def _update(self, name: str, record: StepRecord) -> None:
        t = float(record.t)
        self._latest[name] = (t, record.x)
        self._answer_requests(t)
        self.sinks[name].update(record)
        if name == self.ego and self._info is not None and self._adsb.due("ADSB_VEHICLE", t):
            self._send_adsb(t)

    def _answer_requests(self, t: float) -> None:
        for conn in self.links:
            received, bad = link.receive(conn, limit=50)
            self.bad_packets += bad
            for msg in received:
                for sink in self.sinks.values():
                    sink.answer(conn, msg, t)

    def _send_adsb(self, t: float) -> None:
        ego = self.sinks[self.ego]
        info = self._info
        for name, (t_seen, x) in self._latest.items():
            if name == self.ego:
                continue
            seen = t if t_seen is None else t_seen  # None: standing at its start, known now
            state = messages.vehicle_state(seen, x, info.frame, info.elevation_m)
            ego.emit(adsb_vehicle(self.ml, self._icao[name], name, state, self._emitter[name],
                                  tslc=round(t - seen)), t)

    def close(self) -> None:
        for sink in self.sinks.values():
            sink.close()
        close_links(self.links, self.tlog)
        self.links = []


class _Channel:
    """One aircraft's Sink: its stack starts and updates it; the owner closes what is shared."""

    def __init__(self, owner: TrafficTelemetry, name: str):
        self.owner = owner
        self.name = name

    def start(self, info: RunInfo) -> None:
        self.owner._start(self.name, info)

    def update(self, record: StepRecord) -> None:
        self.owner._update(self.name, record)

    def close(self) -> None:
        pass


def make_traffic_telemetry(mavlink_urls: list[str], tlog_path: Path | None, aircraft: list[tuple[str, float]],
                           vehicles: list[str], *, system_id: int = 1, component_id: int = 1,
                           rates: dict[str, float] | None = None, allow_remote: bool = False):
    """TrafficTelemetry for `taxitest run --mavlink URL... --tlog FILE` on a traffic scenario (None without both)."""
    if not mavlink_urls and tlog_path is None:
        return None
    from taxitest.mavlink.urls import check_link

    if not 0 <= component_id <= 255:
        raise InputError(f"--mavlink-compid {component_id}: expected 0..255 (ground stations expect 1)")
    check_system_ids(system_id, len(aircraft))  # before any link or the tlog is opened
    resolve_rates(rates)
    for url in mavlink_urls:
        check_link(url, allow_remote)
    links = [link.open_link(url, system_id, component_id, allow_remote=allow_remote) for url in mavlink_urls]
    tlog = TlogWriter(Path(tlog_path)) if tlog_path is not None else None
    return TrafficTelemetry(links, tlog, aircraft, vehicles, base_system_id=system_id, component_id=component_id,
                            rates=rates)
