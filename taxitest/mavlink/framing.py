"""MAVLink 2 packets framed with less work per packet than pymavlink's msg.pack(mav), byte for byte the same.

pymavlink's generated pack() builds the payload (field order, struct formats, extensions) and then its
_pack() frames it, building a header object, a bytearray and two CRC objects on the way. Here the
payload still comes from pymavlink's own generated pack(), and the framing is done in a few struct calls:
trailing zero bytes of the payload stripped (MAVLink 2), the 10-byte header, pymavlink's X.25 CRC over
header and payload plus the message's CRC_EXTRA. A signing packer, or a dialect not speaking MAVLink 2,
goes through pymavlink unchanged. Like msg.pack(mav), this leaves the packer's sequence number alone.
"""

from __future__ import annotations

import struct

MAGIC_V2 = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")  # magic, length, incompat, compat, seq, sysid, compid, msgid (24 bit)
CRC = struct.Struct("<H")


def _payload_of(mav, crc_extra, payload, force_mavlink1=False):
    """Stands in for the message's _pack: returns the payload its pack() built."""
    return payload


def pack(ml, msg, mav) -> bytes:
    """The bytes msg.pack(mav) gives, for the dialect module ml (link.dialect())."""
    if mav.signing.sign_outgoing or ml.WIRE_PROTOCOL_VERSION != "2.0":
        return msg.pack(mav)
    msg._pack = _payload_of  # the instance's attribute shadows the method for this one call
    try:
        payload = msg.pack(mav)
    finally:
        del msg._pack
    payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 drops trailing zeros, keeping one byte
    msg_id = msg.get_msgId()  # not msg.id: STATUSTEXT has a field of that name
    body = HEADER.pack(MAGIC_V2, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, msg_id & 0xFFFF,
                       msg_id >> 16) + payload
    crc = ml.x25crc(body[1:])
    crc.accumulate(bytes((type(msg).crc_extra,)))
    return body + CRC.pack(crc.crc)
