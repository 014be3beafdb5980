"""The planned taxi route as a MAVLink mission, so that ground stations draw the path.

Item 0 is the first route point (the generic-autopilot convention; no separate home item).
Every item is MAV_CMD_NAV_WAYPOINT in MAV_FRAME_GLOBAL_INT with z the ground elevation [m MSL].
"""

from __future__ import annotations

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.mavlink.messages import deg_e7

MAX_ITEMS = 65535  # MISSION_COUNT.count is uint16


def route_points(frame: LocalFrame, route_xy: np.ndarray) -> list[tuple[float, float]]:
    """(lat, lon) [deg] of each route waypoint (n, 2) [m]; an empty route gives an empty list."""
    xy = np.asarray(route_xy, dtype=float).reshape(-1, 2)[:MAX_ITEMS]
    if len(xy) == 0:
        return []
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    return list(zip(np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist()))


def mission_item(ml, points, seq: int, elevation_m: float, target_system: int, target_component: int):
    """MISSION_ITEM_INT number seq of the route."""
    lat, lon = points[seq]
    return ml.MAVLink_mission_item_int_message(
        target_system,
        target_component,
        seq,
        ml.MAV_FRAME_GLOBAL_INT,
        ml.MAV_CMD_NAV_WAYPOINT,
        1 if seq == 0 else 0,
        1,
        0.0,
        0.0,
        0.0,
        float("nan"),
        deg_e7(lat),
        deg_e7(lon),
        float(elevation_m),
        ml.MAV_MISSION_TYPE_MISSION,
    )
