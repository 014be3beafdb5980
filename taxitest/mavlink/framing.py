"""MAVLink 2 packets framed with less work per packet than pymavlink's msg.pack(mav), byte for byte the same.

frame() builds a packet from a payload: trailing zero bytes stripped (MAVLink 2, keeping one), the 10-byte
header, and the X.25 CRC (CRC-16/MCRF4XX) over header and payload plus the message's CRC_EXTRA. pack() frames
a pymavlink message: its payload still comes from pymavlink's generated pack(), without the header object,
bytearray and CRC objects pymavlink's _pack builds on the way. A signing packer, or a dialect not speaking
MAVLink 2, goes through pymavlink unchanged. Like msg.pack(mav), neither touches the packer's sequence number.

x25crc() is CRC-16/MCRF4XX (MAVLink's X.25 checksum) from fastcrc's native code, the function pymavlink itself
uses when fastcrc is installed (a dependency of ours); the tests check it against MAVLink's bitwise definition.
"""

from __future__ import annotations

import struct

from fastcrc import crc16

MAGIC_V2 = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")  # magic, length, incompat, compat, seq, sysid, compid, msgid (24 bit)
CRC = struct.Struct("<H")
BYTES = tuple(bytes((value,)) for value in range(256))  # each byte value as a 1-byte string (CRC_EXTRA)
x25crc = crc16.mcrf4xx  # (data, crc=0xFFFF) -> CRC-16/MCRF4XX of data, continuing from crc


def frame(msg_id: int, crc_extra: int, payload: bytes, seq: int, system_id: int, component_id: int) -> bytes:
    """An unsigned MAVLink 2 packet carrying payload (the message's fields as its generated pack() packs them)."""
    payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 drops trailing zeros, keeping one byte
    body = HEADER.pack(MAGIC_V2, len(payload), 0, 0, seq, system_id, component_id, msg_id & 0xFFFF,
                       msg_id >> 16) + payload
    return body + CRC.pack(x25crc(body[1:] + BYTES[crc_extra], 0xFFFF))


def _payload_of(mav, crc_extra, payload, force_mavlink1=False):
    """Stands in for the message's _pack: returns the payload its pack() built."""
    return payload


def pack(ml, msg, mav) -> bytes:
    """The bytes msg.pack(mav) gives, for a pymavlink message and the dialect module ml (link.dialect())."""
    if mav.signing.sign_outgoing or ml.WIRE_PROTOCOL_VERSION != "2.0":
        return msg.pack(mav)
    msg._pack = _payload_of  # the instance's attribute shadows the method for this one call
    try:
        payload = msg.pack(mav)
    finally:
        del msg._pack
    # msg.get_msgId(), not msg.id: STATUSTEXT has a field of that name
    return frame(msg.get_msgId(), type(msg).crc_extra, payload, mav.seq, mav.srcSystem, mav.srcComponent)
