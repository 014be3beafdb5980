"""framing.pack gives byte for byte what pymavlink's msg.pack(mav) gives, for every message the sinks send."""

import numpy as np
import pytest

from taxitest.mavlink import framing, link, messages
from taxitest.mavlink.mission import mission_item

from mavlink_helpers import KLAF, KLAF_ELEVATION, klaf_run

STATES = [np.array([1.0, 2.0, 3.0, 4.0, 0.5, 0.1]), np.zeros(6), np.array([-1e7, 1e7, 400.0, -400.0, -3.0, 9.0]),
          np.array([np.nan, 0.0, np.inf, 0.0, 0.0, -np.inf])]


def _builders(ml, s):
    info = klaf_run()
    points = [(KLAF[0], KLAF[1]), (KLAF[0] + 1e-4, KLAF[1])]
    return {
        "heartbeat": messages.heartbeat(ml), "sys_status": messages.sys_status(ml),
        "extended_sys_state": messages.extended_sys_state(ml),
        "home_position": messages.home_position(ml, s.lat, s.lon, s.alt, s.t),
        "global_position_int": messages.global_position_int(ml, s), "attitude": messages.attitude(ml, s),
        "vfr_hud": messages.vfr_hud(ml, s), "gps_raw_int": messages.gps_raw_int(ml, s),
        "named_value_float": messages.named_value_float(ml, s.t, "h_obs_min", 0.0),
        "statustext": messages.statustext(ml, f"taxitest run {info.name} finished"),  # has a field named id
        "statustext_empty": messages.statustext(ml, ""),  # an all-zero payload keeps one byte
        "param_value": ml.MAVLink_param_value_message(b"TT_RATE_POS", 5.0, ml.MAV_PARAM_TYPE_REAL32, 6, 2),
        "mission_count": ml.MAVLink_mission_count_message(255, 190, 2, 0),
        "mission_item": mission_item(ml, points, 1, KLAF_ELEVATION, 255, 190),
        "command_ack": ml.MAVLink_command_ack_message(410, ml.MAV_RESULT_ACCEPTED, 0, 0, 255, 190),
        "hil_state_quaternion": messages.hil_state_quaternion(ml, s),
    }


@pytest.mark.parametrize("x", STATES, ids=["moving", "rest", "huge", "not_finite"])
@pytest.mark.parametrize("seq", [0, 1, 255])
@pytest.mark.parametrize("ids", [(1, 1), (255, 0), (7, 190)])
def test_the_same_bytes_as_pymavlink(x, seq, ids):
    ml = link.dialect()
    state = messages.vehicle_state(12.345, x, klaf_run().frame, KLAF_ELEVATION, throttle=0.4)
    for name, msg in _builders(ml, state).items():
        ours, theirs = link.encoder(*ids), link.encoder(*ids)
        ours.seq = theirs.seq = seq
        expected = _builders(ml, state)[name].pack(theirs)
        assert framing.pack(ml, msg, ours) == expected, name
        assert ours.seq == seq  # like msg.pack, it leaves numbering to the caller
        decoded = ml.MAVLink(None).decode(bytearray(expected))  # and pymavlink reads it back (CRC checked)
        assert decoded.get_msgId() == msg.get_msgId()


def test_a_signing_packer_gets_pymavlink_s_signed_packet():
    ml = link.dialect()
    ours, theirs = link.encoder(1, 1), link.encoder(1, 1)
    for mav in (ours, theirs):
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.timestamp = b"k" * 32, True, 1000
    packet = framing.pack(ml, messages.heartbeat(ml), ours)
    assert packet == messages.heartbeat(ml).pack(theirs) and len(packet) == 12 + 9 + 13
