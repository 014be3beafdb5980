"""MAVLink 2 packets framed with less work per packet than pymavlink's msg.pack(mav), byte for byte the same.

frame() builds a packet from a payload: trailing zero bytes stripped (MAVLink 2, keeping one), the 10-byte
header, and the X.25 CRC (CRC-16/MCRF4XX) over header and payload plus the message's CRC_EXTRA. pack() frames
a pymavlink message: its payload still comes from pymavlink's generated pack(), without the header object,
bytearray and CRC objects pymavlink's _pack builds on the way. A signing packer, or a dialect not speaking
MAVLink 2, goes through pymavlink unchanged. Like msg.pack(mav), neither touches the packer's sequence number.

x25crc() is CRC-16/MCRF4XX (polynomial 0x1021 reflected, i.e. 0x8408, initial value 0xFFFF, no final XOR)
computed by the C code of binascii.crc_hqx, which is the same polynomial unreflected. Mirroring every bit
maps one onto the other: a reflected register fed byte b steps exactly as the bit-reversed register of the
unreflected CRC fed the bit-reversed byte rev8(b) (the shift directions swap and rev16(0x8408) = 0x1021).
So MCRF4XX(data, init) = rev16(crc_hqx(rev8 of each byte of data, rev16(init))). Both one-byte steps are linear
over GF(2) in (register, byte), so the test's check of the step on the 24 unit vectors covers all 2^24 pairs,
and induction over the bytes covers any data.
"""

from __future__ import annotations

import binascii
import struct

MAGIC_V2 = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")  # magic, length, incompat, compat, seq, sysid, compid, msgid (24 bit)
CRC = struct.Struct("<H")
BIT_REVERSED = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))  # rev8 as a bytes.translate table


def x25crc(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of data, continuing from crc (MAVLink's X.25 checksum)."""
    rev = BIT_REVERSED
    start = rev[crc & 0xFF] << 8 | rev[crc >> 8]
    out = binascii.crc_hqx(data.translate(rev), start)
    return rev[out & 0xFF] << 8 | rev[out >> 8]


def frame(msg_id: int, crc_extra: int, payload: bytes, seq: int, system_id: int, component_id: int) -> bytes:
    """An unsigned MAVLink 2 packet carrying payload (the message's fields as its generated pack() packs them)."""
    payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 drops trailing zeros, keeping one byte
    body = HEADER.pack(MAGIC_V2, len(payload), 0, 0, seq, system_id, component_id, msg_id & 0xFFFF,
                       msg_id >> 16) + payload
    return body + CRC.pack(x25crc(body[1:] + bytes((crc_extra,))))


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
