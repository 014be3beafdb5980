"""framing: the X.25 CRC is MAVLink's, and framing.pack gives byte for byte what pymavlink's msg.pack(mav) gives."""

import random

import pytest
from pymavlink.generator.mavcrc import x25crc_slow

from taxitest.mavlink import framing, link
from taxitest.mavlink.mission import mission_item

from mavlink_helpers import KLAF, KLAF_ELEVATION


def _reference(data: bytes, crc: int) -> int:
    """pymavlink's bitwise CRC-16/MCRF4XX (pure Python, from MAVLink's checksum.h), continuing from crc."""
    ref = x25crc_slow()
    ref.crc = crc
    ref.accumulate(data)
    return ref.crc


def test_the_crc_steps_as_mavlink_s_for_every_register_and_byte():
    """A CRC's one-byte step (register r, byte b) -> r' is linear over GF(2) (shifts and XORs, no constant):
    equal to the bitwise definition on the 24 unit vectors and at 0, it is equal for all 2^24 pairs, and a
    longer buffer is the steps one after another (the next test checks buffers too)."""
    units = [(1 << k, 0) for k in range(16)] + [(0, 1 << k) for k in range(8)] + [(0, 0)]
    for register, byte in units:
        assert framing.x25crc(bytes((byte,)), register) == _reference(bytes((byte,)), register), (register, byte)


def test_the_crc_of_buffers_is_mavlink_s():
    rng = random.Random(15)
    buffers = [b"", b"\x00", b"\xff" * 300, *(rng.randbytes(rng.randint(1, 300)) for _ in range(300))]
    for data in buffers:
        assert framing.x25crc(data) == _reference(data, 0xFFFF)
        start = rng.randint(0, 0xFFFF)
        assert framing.x25crc(data, start) == _reference(data, start)


def _messages(ml):
    """The pymavlink messages the sink sends: its answers to ground stations, and a STATUSTEXT."""
    points = [(KLAF[0], KLAF[1]), (KLAF[0] + 1e-4, KLAF[1])]
    return {
        "param_value": ml.MAVLink_param_value_message(b"TT_RATE_POS", 5.0, ml.MAV_PARAM_TYPE_REAL32, 6, 2),
        "mission_count": ml.MAVLink_mission_count_message(255, 190, 2, 0),
        "mission_item": mission_item(ml, points, 1, KLAF_ELEVATION, 255, 190),
        "mission_ack": ml.MAVLink_mission_ack_message(255, 190, ml.MAV_MISSION_DENIED, 0),
        "command_ack": ml.MAVLink_command_ack_message(410, ml.MAV_RESULT_ACCEPTED, 0, 0, 255, 190),
        "statustext": ml.MAVLink_statustext_message(6, b"taxitest run x finished"),  # has a field named id
        "statustext_empty": ml.MAVLink_statustext_message(0, b""),  # an all-zero payload keeps one byte
    }


@pytest.mark.parametrize("seq", [0, 1, 255])
@pytest.mark.parametrize("ids", [(1, 1), (255, 0), (7, 190)])
def test_the_same_bytes_as_pymavlink(seq, ids):
    ml = link.dialect()
    for name, msg in _messages(ml).items():
        ours, theirs = link.encoder(*ids), link.encoder(*ids)
        ours.seq = theirs.seq = seq
        expected = _messages(ml)[name].pack(theirs)
        assert framing.pack(ml, msg, ours) == expected, name
        assert ours.seq == seq  # like msg.pack, it leaves numbering to the caller
        decoded = ml.MAVLink(None).decode(bytearray(expected))  # and pymavlink reads it back (CRC checked)
        assert decoded.get_msgId() == msg.get_msgId()


def test_a_signing_packer_gets_pymavlink_s_signed_packet():
    ml = link.dialect()
    ours, theirs = link.encoder(1, 1), link.encoder(1, 1)
    for mav in (ours, theirs):
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.timestamp = b"k" * 32, True, 1000
    msg = ml.MAVLink_mission_count_message(255, 190, 2, 0)
    packet = framing.pack(ml, msg, ours)
    assert packet == ml.MAVLink_mission_count_message(255, 190, 2, 0).pack(theirs) and len(packet) == 12 + 4 + 13
