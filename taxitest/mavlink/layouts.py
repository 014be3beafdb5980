"""The wire layouts of the messages a run streams, packed without building pymavlink objects.

A run streams a few message types thousands of times; a pymavlink message object and its generated pack()
cost several µs each. A Layout holds what pymavlink's generated class holds for one type: its id, CRC_EXTRA
and the payload's struct format with the fields in wire order (MAVLink sorts them by type size, extensions
last). Fields(layout, values) is one message, its values in that order; pack() makes its packet with
framing.frame. tests/mavlink/test_layouts.py checks every Layout against pymavlink's class and the packets
byte for byte against msg.pack(mav). to_message() gives pymavlink's object for the same message, which a
signing packer uses (signing is rare and pymavlink's own code then signs).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import NamedTuple

from taxitest.mavlink import framing


@dataclass(frozen=True)
class Layout:
    """One message type on the wire. fields: (name, array length, 0 for one value) in wire order; a char
    array is one value (bytes)."""

    name: str  # MAVLink's name, e.g. "GLOBAL_POSITION_INT"
    msg_id: int
    crc_extra: int
    format: str  # struct format of the payload
    fields: tuple[tuple[str, int], ...]
    payload: struct.Struct = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "payload", struct.Struct(self.format))


def _names(*names: str) -> tuple[tuple[str, int], ...]:
    return tuple((name, 0) for name in names)


HEARTBEAT = Layout("HEARTBEAT", 0, 50, "<IBBBBB",
                   _names("custom_mode", "type", "autopilot", "base_mode", "system_status", "mavlink_version"))
SYS_STATUS = Layout("SYS_STATUS", 1, 124, "<IIIHHhHHHHHHbIII", _names(
    "onboard_control_sensors_present", "onboard_control_sensors_enabled", "onboard_control_sensors_health", "load",
    "voltage_battery", "current_battery", "drop_rate_comm", "errors_comm", "errors_count1", "errors_count2",
    "errors_count3", "errors_count4", "battery_remaining", "onboard_control_sensors_present_extended",
    "onboard_control_sensors_enabled_extended", "onboard_control_sensors_health_extended"))
EXTENDED_SYS_STATE = Layout("EXTENDED_SYS_STATE", 245, 130, "<BB", _names("vtol_state", "landed_state"))
HOME_POSITION = Layout("HOME_POSITION", 242, 104, "<iiifff4ffffQ", (
    *_names("latitude", "longitude", "altitude", "x", "y", "z"), ("q", 4),
    *_names("approach_x", "approach_y", "approach_z", "time_usec")))
GLOBAL_POSITION_INT = Layout("GLOBAL_POSITION_INT", 33, 104, "<IiiiihhhH",
                             _names("time_boot_ms", "lat", "lon", "alt", "relative_alt", "vx", "vy", "vz", "hdg"))
ATTITUDE = Layout("ATTITUDE", 30, 39, "<Iffffff",
                  _names("time_boot_ms", "roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"))
VFR_HUD = Layout("VFR_HUD", 74, 20, "<ffffhH", _names("airspeed", "groundspeed", "alt", "climb", "heading", "throttle"))
GPS_RAW_INT = Layout("GPS_RAW_INT", 24, 24, "<QiiiHHHHBBiIIIIH", _names(
    "time_usec", "lat", "lon", "alt", "eph", "epv", "vel", "cog", "fix_type", "satellites_visible", "alt_ellipsoid",
    "h_acc", "v_acc", "vel_acc", "hdg_acc", "yaw"))
NAMED_VALUE_FLOAT = Layout("NAMED_VALUE_FLOAT", 251, 170, "<If10s", _names("time_boot_ms", "value", "name"))
STATUSTEXT = Layout("STATUSTEXT", 253, 83, "<B50sHB", _names("severity", "text", "id", "chunk_seq"))

LAYOUTS = (HEARTBEAT, SYS_STATUS, EXTENDED_SYS_STATE, HOME_POSITION, GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD,
           GPS_RAW_INT, NAMED_VALUE_FLOAT, STATUSTEXT)


class Fields(NamedTuple):
    """One message: its layout and its values in wire order (arrays flattened)."""

    layout: Layout
    values: tuple


def pack(fields: Fields, mav) -> bytes:
    """The bytes to_message(ml, fields).pack(mav) gives, for a packer mav (its seq, ids and signing)."""
    if mav.signing.sign_outgoing:
        from taxitest.mavlink import link

        return to_message(link.dialect(), fields).pack(mav)
    layout = fields.layout
    return framing.frame(layout.msg_id, layout.crc_extra, layout.payload.pack(*fields.values), mav.seq,
                         mav.srcSystem, mav.srcComponent)


def to_message(ml, fields: Fields):
    """pymavlink's message object (dialect module ml) with the same values."""
    layout, values = fields
    kwargs, index = {}, 0
    for name, length in layout.fields:
        kwargs[name] = list(values[index:index + length]) if length else values[index]
        index += length or 1
    return getattr(ml, f"MAVLink_{layout.name.lower()}_message")(**kwargs)


@dataclass
class Numbering:
    """A packer for a tlog without links: the attributes layouts.pack and framing.pack read of pymavlink's
    MAVLink object (its sequence number, ids, and signing, never on), without importing pymavlink."""

    srcSystem: int  # noqa: N815 - pymavlink's names
    srcComponent: int  # noqa: N815
    seq: int = 0
    signing: SimpleNamespace = field(default_factory=lambda: SimpleNamespace(sign_outgoing=False))
