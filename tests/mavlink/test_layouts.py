"""layouts: every Layout is pymavlink's message class on the wire, its packets are msg.pack(mav) byte for byte,
and the streamed messages carry what the pymavlink builders they replaced carried."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from taxitest.mavlink import layouts, link, messages

from mavlink_helpers import KLAF_ELEVATION, klaf_run

EXTREMES = {  # struct code -> values at and near the ends of its range
    "B": [0, 1, 255], "b": [-128, 0, 127], "H": [0, 1, 65535], "h": [-32768, 0, 32767],
    "I": [0, 1, 2**32 - 1], "i": [-(2**31), 0, 2**31 - 1], "Q": [0, 1, 2**64 - 1],
    "f": [0.0, -0.0, math.nan, math.inf, -math.inf, 3.4028234663852886e38, -1.401298464324817e-45, 1e-50, 1.5],
}
STRATEGIES = {
    "B": st.integers(0, 255), "b": st.integers(-128, 127), "H": st.integers(0, 65535),
    "h": st.integers(-32768, 32767), "I": st.integers(0, 2**32 - 1), "i": st.integers(-(2**31), 2**31 - 1),
    "Q": st.integers(0, 2**64 - 1), "f": st.floats(width=32),
}


def _codes(layout):
    """(struct code, length of a char array or 0) per value in wire order: 'iii4fQ10s' gives i, i, i, f x4, Q, s."""
    out = []
    for count, code in re.findall(r"(\d*)([a-zA-Z])", layout.format[1:]):
        n = int(count or 1)
        out += [("s", n)] if code == "s" else [(code, 0)] * n
    return out


def _text_values(length):
    return [b"", b"a", b"x" * length, b"ab\x00cd", bytes(range(1, length + 1))]


def _extreme_rows(layout):
    """Rows of values that, between them, give every field each of its extremes."""
    columns = [_text_values(n) if code == "s" else EXTREMES[code] for code, n in _codes(layout)]
    depth = max(map(len, columns))
    return [tuple(col[k % len(col)] for col in columns) for k in range(depth)]


def _assert_same_packet(ml, fields, seq, ids):
    ours, theirs = link.encoder(*ids), link.encoder(*ids)
    ours.seq = theirs.seq = seq
    expected = layouts.to_message(ml, fields).pack(theirs)
    assert layouts.pack(fields, ours) == expected, fields
    assert ours.seq == seq  # like msg.pack, numbering is the caller's
    return expected


@pytest.mark.parametrize("layout", layouts.LAYOUTS, ids=lambda layout: layout.name)
def test_a_layout_is_pymavlink_s_class(layout):
    cls = getattr(link.dialect(), f"MAVLink_{layout.name.lower()}_message")
    assert (cls.id, cls.crc_extra, cls.unpacker.format) == (layout.msg_id, layout.crc_extra, layout.format)
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    wanted = [(name, 0 if types[name] == "char" else length) for name, length in zip(cls.ordered_fieldnames,
                                                                                    cls.array_lengths)]
    assert list(layout.fields) == wanted


@pytest.mark.parametrize("layout", layouts.LAYOUTS, ids=lambda layout: layout.name)
@pytest.mark.parametrize("seq, ids", [(0, (1, 1)), (255, (255, 0)), (17, (7, 190))])
def test_extreme_values_pack_as_pymavlink_packs_them(layout, seq, ids):
    ml = link.dialect()
    for values in _extreme_rows(layout):
        packet = _assert_same_packet(ml, layouts.Fields(layout, values), seq, ids)
        assert ml.MAVLink(None).decode(bytearray(packet)).get_msgId() == layout.msg_id  # CRC checked


WITH_FLOATS = [layout for layout in layouts.LAYOUTS if any(code == "f" for code, _ in _codes(layout))]


@pytest.mark.parametrize("layout", WITH_FLOATS, ids=lambda layout: layout.name)
def test_values_beyond_a_float32_fail_as_in_pymavlink(layout):
    codes = _codes(layout)
    values = tuple(1e39 if code == "f" else (b"" if code == "s" else 0) for code, _ in codes)
    fields = layouts.Fields(layout, values)
    with pytest.raises(OverflowError):
        layouts.to_message(link.dialect(), fields).pack(link.encoder(1, 1))
    with pytest.raises(OverflowError):
        layouts.pack(fields, link.encoder(1, 1))


@st.composite
def _fields(draw):
    layout = draw(st.sampled_from(layouts.LAYOUTS))
    values = tuple(draw(st.binary(max_size=n + 2) if code == "s" else STRATEGIES[code]) for code, n in _codes(layout))
    return layouts.Fields(layout, values)


@settings(max_examples=400, deadline=None)
@given(_fields(), st.integers(0, 255), st.integers(1, 255), st.integers(0, 255))
def test_any_values_pack_as_pymavlink_packs_them(fields, seq, system_id, component_id):
    _assert_same_packet(link.dialect(), fields, seq, (system_id, component_id))


def test_a_signing_packer_gets_pymavlink_s_signed_packet():
    ours, theirs = link.encoder(1, 1), link.encoder(1, 1)
    for mav in (ours, theirs):
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.timestamp = b"k" * 32, True, 1000
    fields = messages.heartbeat()
    packet = layouts.pack(fields, ours)
    assert packet == layouts.to_message(link.dialect(), fields).pack(theirs) and len(packet) == 12 + 9 + 13


def test_the_tlog_numbering_packs_as_an_encoder():
    numbering, encoder = layouts.Numbering(9, 3, seq=200), link.encoder(9, 3)
    encoder.seq = 200
    assert layouts.pack(messages.sys_status(), numbering) == layouts.pack(messages.sys_status(), encoder)


# -- the streamed messages: what the pymavlink builders they replaced gave ------------------------------------
def _reference_messages(ml, s, t, name, value, text):
    """The builders as they were written against pymavlink's classes and constants."""
    base_mode = ml.MAV_MODE_FLAG_SAFETY_ARMED | ml.MAV_MODE_FLAG_AUTO_ENABLED | ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    sensors = ml.MAV_SYS_STATUS_SENSOR_GPS | ml.MAV_SYS_STATUS_GEOFENCE
    heading = messages.clamp_int(s.heading_deg, 0, 359) if round(s.heading_deg) < 360 else 0
    return [
        ml.MAVLink_heartbeat_message(ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_GENERIC, base_mode, 0,
                                     ml.MAV_STATE_ACTIVE, 3),
        ml.MAVLink_heartbeat_message(ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_GENERIC, base_mode, 0,
                                     ml.MAV_STATE_POWEROFF, 3),
        ml.MAVLink_sys_status_message(sensors, sensors, sensors, 0, 0, -1, -1, 0, 0, 0, 0, 0, 0),
        ml.MAVLink_extended_sys_state_message(ml.MAV_VTOL_STATE_UNDEFINED, ml.MAV_LANDED_STATE_ON_GROUND),
        ml.MAVLink_home_position_message(messages.deg_e7(s.lat), messages.deg_e7(s.lon), messages.mm(s.alt), 0.0, 0.0,
                                         0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, messages.time_usec(t)),
        ml.MAVLink_global_position_int_message(
            messages.time_boot_ms(s.t), messages.deg_e7(s.lat), messages.deg_e7(s.lon), messages.mm(s.alt), 0,
            messages.int16(s.v_north * 100.0), messages.int16(s.v_east * 100.0), 0,
            messages.centidegrees(s.heading_deg)),
        ml.MAVLink_attitude_message(messages.time_boot_ms(s.t), 0.0, 0.0, s.yaw, 0.0, 0.0, s.yaw_rate),
        ml.MAVLink_vfr_hud_message(s.ground_speed, s.ground_speed, heading, messages.uint16(s.throttle * 100.0),
                                   s.alt, 0.0),
        ml.MAVLink_gps_raw_int_message(
            messages.time_usec(s.t), ml.GPS_FIX_TYPE_3D_FIX, messages.deg_e7(s.lat), messages.deg_e7(s.lon),
            messages.mm(s.alt), 100, 150, messages.uint16(s.ground_speed * 100.0), messages.centidegrees(s.course_deg),
            12),
        ml.MAVLink_named_value_float_message(messages.time_boot_ms(t), name[:10].encode("ascii"), float(value)),
        ml.MAVLink_statustext_message(ml.MAV_SEVERITY_INFO, text[:50].encode("ascii", "replace")),
        ml.MAVLink_statustext_message(ml.MAV_SEVERITY_WARNING, text[:50].encode("ascii", "replace")),
    ]


def _streamed(ml, s, t, name, value, text):
    return [
        messages.heartbeat(), messages.heartbeat(ml.MAV_STATE_POWEROFF), messages.sys_status(),
        messages.extended_sys_state(), messages.home_position(s.lat, s.lon, s.alt, t), messages.global_position_int(s),
        messages.attitude(s), messages.vfr_hud(s), messages.gps_raw_int(s), messages.named_value_float(t, name, value),
        messages.statustext(text), messages.statustext(text, ml.MAV_SEVERITY_WARNING),
    ]


STATES = [np.array([1.0, 2.0, 3.0, 4.0, 0.5, 0.1]), np.zeros(6), np.array([-1e7, 1e7, 400.0, -400.0, -3.0, 9.0]),
          np.array([np.nan, 0.0, np.inf, 0.0, 0.0, -np.inf]), np.array([0.0, 0.0, 0.01, 0.0, math.pi / 2, 0.0])]


@pytest.mark.parametrize("x", STATES, ids=["moving", "rest", "huge", "not_finite", "north"])
@pytest.mark.parametrize("t", [0.0, 12.345, 1e7])
def test_the_streamed_messages_are_those_of_the_pymavlink_builders(x, t):
    ml = link.dialect()
    for throttle, name, value, text in [(0.4, "h_obs_min", 0.0, "taxitest run klaf-test finished"),
                                        (math.nan, "solve_ms_and_more", -1e30, ""), (7.0, "x", math.inf, "é" * 60)]:
        s = messages.vehicle_state(t, x, klaf_run().frame, KLAF_ELEVATION, throttle=throttle)
        for ours, reference in zip(_streamed(ml, s, t, name, value, text), _reference_messages(ml, s, t, name, value,
                                                                                              text), strict=True):
            mine, theirs = link.encoder(1, 1), link.encoder(1, 1)
            assert layouts.pack(ours, mine) == reference.pack(theirs), ours.layout.name


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.floats(allow_nan=True), st.integers(-(2**70), 2**70)))
def test_clamp_int_is_the_rounding_clipped_to_the_range(value):
    for low, high in [(-32768, 32767), (0, 65535), (-(2**31), 2**31 - 1)]:
        if isinstance(value, float) and not math.isfinite(value):
            expected = low if math.isnan(value) else (high if value > 0 else low)
        else:
            expected = int(min(max(round(value), low), high))
        assert messages.clamp_int(value, low, high) == expected


def test_vehicle_state_takes_arrays_and_sequences_alike():
    frame = klaf_run().frame
    x = np.array([10.0, -20.0, 1.0, 2.0, 0.3, -0.1])
    assert messages.vehicle_state(1.0, x, frame, 185.0) == messages.vehicle_state(1.0, x.tolist(), frame, 185.0)
