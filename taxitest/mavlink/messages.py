"""Vehicle state -> MAVLink messages, with every field converted, wrapped and clamped to its wire type.

Inputs are SI in the local ENU frame (x = [p_x, p_y, v_x, v_y, θ, ω]); MAVLink wants degE7, mm,
cm/s in NED, centidegrees and a clockwise heading ψ = 90° − θ (taxitest.frames), so the conversions live here.
The messages a run streams are built as layouts.Fields (values in wire order, packed without pymavlink;
layouts.to_message gives pymavlink's object); the HIL messages take the dialect module `ml` (link.dialect())
and return pymavlink message objects.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from taxitest.frames import LocalFrame, theta_to_yaw
from taxitest.mavlink import layouts
from taxitest.mavlink.layouts import Fields
from taxitest.units import G0

UINT16_MAX = 65535
# MAVLink enum values (common.xml) of the streamed messages
MAV_TYPE_FIXED_WING = 1
MAV_AUTOPILOT_GENERIC = 0
HEARTBEAT_BASE_MODE = 128 | 4 | 1  # MAV_MODE_FLAG_SAFETY_ARMED | _AUTO_ENABLED | _CUSTOM_MODE_ENABLED
MAV_STATE_ACTIVE = 4
GPS_FIX_TYPE_3D_FIX = 3
MAV_SYS_STATUS_SENSOR_GPS = 32
MAV_SYS_STATUS_GEOFENCE = 1 << 20
MAV_VTOL_STATE_UNDEFINED = 0
MAV_LANDED_STATE_ON_GROUND = 1
MAV_SEVERITY_INFO = 6


def clamp_int(value: float, low: int, high: int) -> int:
    """Round to the nearest integer inside [low, high] (half to even); NaN becomes low, ±inf an end."""
    if value != value:  # NaN
        return low
    if value >= high:
        return high
    if value <= low:
        return low
    return int(round(value))  # strictly inside: so is its rounding


def int16(value: float) -> int:
    return clamp_int(value, -32768, 32767)


def uint16(value: float) -> int:
    return clamp_int(value, 0, UINT16_MAX)


def centidegrees(angle_deg: float) -> int:
    """An angle [deg] as centidegrees in 0..35999 (36000 would be rejected by strict readers)."""
    cdeg = int(round(float(angle_deg) * 100.0)) % 36000
    return cdeg


def time_boot_ms(t: float) -> int:
    """Simulated time [s] as uint32 milliseconds (wraps after 49.7 days)."""
    return int(round(t * 1000.0)) & 0xFFFFFFFF


def time_usec(t: float) -> int:
    """Simulated time [s] as uint64 microseconds."""
    return max(int(round(t * 1e6)), 0)


def deg_e7(angle_deg: float) -> int:
    return clamp_int(angle_deg * 1e7, -(2**31), 2**31 - 1)


def mm(length_m: float) -> int:
    return clamp_int(length_m * 1000.0, -(2**31), 2**31 - 1)


class VehicleState(NamedTuple):
    """The aircraft as MAVLink sees it, still in SI: geodetic position, NED velocity, heading, rates."""

    t: float  # simulated time [s]
    lat: float  # [deg]
    lon: float  # [deg]
    alt: float  # [m MSL]
    v_north: float  # [m/s]
    v_east: float  # [m/s]
    yaw: float  # heading ψ [rad], clockwise from north, in (−π, π]
    yaw_rate: float  # r = −ω [rad/s], right turn positive
    accel_forward: float  # body FRD specific force, gravity included [m/s²]
    accel_right: float
    accel_down: float
    throttle: float  # 0..1, for the HUD

    @property
    def ground_speed(self) -> float:
        return math.hypot(self.v_north, self.v_east)

    @property
    def heading_deg(self) -> float:
        return math.degrees(self.yaw) % 360.0

    @property
    def course_deg(self) -> float:
        """Direction of travel [deg]; the heading while (almost) standing still."""
        if self.ground_speed < 0.05:
            return self.heading_deg
        return math.degrees(math.atan2(self.v_east, self.v_north)) % 360.0


def vehicle_state(
    t: float,
    x: np.ndarray,
    frame: LocalFrame,
    elevation_m: float,
    accel_enu: tuple[float, float] = (0.0, 0.0),
    throttle: float = 0.0,
    geodetic: tuple[float, float] | None = None,
) -> VehicleState:
    """Build a VehicleState from the unicycle state x (an array or a sequence of floats) and the ENU
    acceleration [m/s²] (for HIL_SENSOR). geodetic: x's (lat, lon) [deg] if already known (frame.to_geodetic
    of many states at once costs far less per state)."""
    px, py, vx, vy, theta, omega = map(float, x[:6])
    lat, lon = frame.to_geodetic(px, py) if geodetic is None else geodetic
    ax, ay = accel_enu
    cos, sin = math.cos(theta), math.sin(theta)
    return VehicleState(
        float(t),
        float(lat),
        float(lon),
        float(elevation_m),
        vy,  # north
        vx,  # east
        theta_to_yaw(theta),
        -omega,
        ax * cos + ay * sin,  # forward
        ax * sin - ay * cos,  # right
        -G0,
        min(max(float(throttle), 0.0), 1.0) if math.isfinite(throttle) else 0.0,
    )


def heartbeat(system_status: int = MAV_STATE_ACTIVE) -> Fields:
    """An armed fixed-wing vehicle in auto mode (generic autopilot), MAVLink version 3."""
    return Fields(layouts.HEARTBEAT, (0, MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_GENERIC, HEARTBEAT_BASE_MODE,
                                      system_status, 3))


def global_position_int(s: VehicleState) -> Fields:
    return Fields(layouts.GLOBAL_POSITION_INT, (
        time_boot_ms(s.t),
        deg_e7(s.lat),
        deg_e7(s.lon),
        mm(s.alt),
        0,  # relative altitude: on the ground
        int16(s.v_north * 100.0),
        int16(s.v_east * 100.0),
        0,
        centidegrees(s.heading_deg),
    ))


def attitude(s: VehicleState) -> Fields:
    return Fields(layouts.ATTITUDE, (time_boot_ms(s.t), 0.0, 0.0, s.yaw, 0.0, 0.0, s.yaw_rate))


def vfr_hud(s: VehicleState) -> Fields:
    heading = clamp_int(s.heading_deg, 0, 359) if round(s.heading_deg) < 360 else 0
    speed = s.ground_speed
    return Fields(layouts.VFR_HUD, (speed, speed, s.alt, 0.0, heading, uint16(s.throttle * 100.0)))


def gps_raw_int(s: VehicleState) -> Fields:
    return Fields(layouts.GPS_RAW_INT, (
        time_usec(s.t),
        deg_e7(s.lat),
        deg_e7(s.lon),
        mm(s.alt),
        100,  # HDOP × 100
        150,  # VDOP × 100
        uint16(s.ground_speed * 100.0),
        centidegrees(s.course_deg),
        GPS_FIX_TYPE_3D_FIX,
        12,  # satellites
        0, 0, 0, 0, 0, 0,  # extensions: not known
    ))


def sys_status() -> Fields:
    """All sensors healthy, including the geofence bit (else MAVProxy reports a fence breach); no battery."""
    sensors = MAV_SYS_STATUS_SENSOR_GPS | MAV_SYS_STATUS_GEOFENCE
    return Fields(layouts.SYS_STATUS, (sensors, sensors, sensors, 0, 0, -1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0))


def extended_sys_state() -> Fields:
    return Fields(layouts.EXTENDED_SYS_STATE, (MAV_VTOL_STATE_UNDEFINED, MAV_LANDED_STATE_ON_GROUND))


def home_position(lat: float, lon: float, alt: float, t: float) -> Fields:
    return Fields(layouts.HOME_POSITION, (
        deg_e7(lat), deg_e7(lon), mm(alt), 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, time_usec(t)))


def named_value_float(t: float, name: str, value: float) -> Fields:
    """NAMED_VALUE_FLOAT; name is at most 10 characters on the wire."""
    return Fields(layouts.NAMED_VALUE_FLOAT, (time_boot_ms(t), float(value), name[:10].encode("ascii")))


def statustext(text: str, severity: int = MAV_SEVERITY_INFO) -> Fields:
    return Fields(layouts.STATUSTEXT, (severity, text[:50].encode("ascii", "replace"), 0, 0))


def yaw_quaternion(yaw: float) -> list[float]:
    """[w, x, y, z] of a pure yaw ψ [rad] about the NED down axis (level aircraft)."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def hil_state_quaternion(ml, s: VehicleState):
    return ml.MAVLink_hil_state_quaternion_message(
        time_usec(s.t),
        yaw_quaternion(s.yaw),
        0.0,
        0.0,
        s.yaw_rate,
        deg_e7(s.lat),
        deg_e7(s.lon),
        mm(s.alt),
        int16(s.v_north * 100.0),
        int16(s.v_east * 100.0),
        0,
        uint16(s.ground_speed * 100.0),
        uint16(s.ground_speed * 100.0),
        int16(s.accel_forward / G0 * 1000.0),
        int16(s.accel_right / G0 * 1000.0),
        int16(s.accel_down / G0 * 1000.0),
    )


def local_position_ned(ml, t: float, x: np.ndarray):
    """LOCAL_POSITION_NED about the airport reference: float32 position, far finer than degE7."""
    px, py, vx, vy = (float(v) for v in x[:4])
    return ml.MAVLink_local_position_ned_message(time_boot_ms(t), py, px, 0.0, vy, vx, 0.0)


def hil_gps(ml, s: VehicleState):
    return ml.MAVLink_hil_gps_message(
        time_usec(s.t),
        3,
        deg_e7(s.lat),
        deg_e7(s.lon),
        mm(s.alt),
        100,
        150,
        uint16(s.ground_speed * 100.0),
        int16(s.v_north * 100.0),
        int16(s.v_east * 100.0),
        0,
        centidegrees(s.course_deg),
        12,
    )


def standard_pressure_hpa(alt_m: float) -> float:
    """ISA static pressure [hPa] at an altitude [m]."""
    return 1013.25 * (1.0 - 2.25577e-5 * alt_m) ** 5.25588


def hil_sensor(ml, s: VehicleState):
    """HIL_SENSOR: body FRD specific force incl. gravity [m/s²], gyro [rad/s], a simple magnetic field [gauss]."""
    horizontal, down = 0.2, 0.45  # a mid-latitude field, enough for a compass heading
    mag_x = horizontal * math.cos(s.yaw)
    mag_y = -horizontal * math.sin(s.yaw)
    return ml.MAVLink_hil_sensor_message(
        time_usec(s.t),
        s.accel_forward,
        s.accel_right,
        s.accel_down,
        0.0,
        0.0,
        s.yaw_rate,
        mag_x,
        mag_y,
        down,
        standard_pressure_hpa(s.alt),
        0.5 * 1.225 * s.ground_speed**2 / 100.0,
        s.alt,
        15.0 - 0.0065 * s.alt,
        0x1FFF,
    )
