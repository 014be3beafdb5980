"""Tiny fixtures for the MAVLink tests: a KLAF run, hand-made step records, a PD controller."""

from __future__ import annotations

import math
import socket

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import ControlInfo, Pose, RunInfo, StepRecord

KLAF = (40.412304, -86.936898)
KLAF_ELEVATION = 185.9  # [m MSL]


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def klaf_run(route_xy=None) -> RunInfo:
    route = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 80.0]]) if route_xy is None else route_xy
    return RunInfo("klaf-test", LocalFrame(*KLAF), KLAF_ELEVATION, route, Pose(0.0, 0.0, 0.0, 3.0))


def straight_records(n: int = 50, dt: float = 0.1, speed: float = 3.0) -> list[StepRecord]:
    """A run heading east then curving north: x = [px, py, vx, vy, θ, ω]."""
    records = []
    for k in range(n):
        t = k * dt
        theta = 0.02 * t
        x = np.array([speed * t, 0.5 * t * t, speed * math.cos(theta), speed * math.sin(theta), theta, 0.02])
        records.append(StepRecord(t, x, np.array([0.3, 0.0]), x[:2].copy(), theta, 20.0 - t, float("inf") if k % 4 == 0
                                  else 50.0, 0.1 * t, ControlInfo(solve_ms=1.5), {"throttle": 0.4}))
    return records


class PDController:
    """Holds 3 m/s and steers onto the line y = 10 m heading east; runs every dt [s]."""

    def __init__(self, dt: float = 0.1):
        self.dt = dt

    def make_step(self, t: float, x: np.ndarray):
        px, py, vx, vy, th, om = x
        speed = vx * math.cos(th) + vy * math.sin(th)
        u_f = float(np.clip(1.0 * (3.0 - speed) + 0.9, -3.0, 3.0))
        theta_ref = float(np.clip(0.05 * (10.0 - py), -0.6, 0.6))
        err = math.atan2(math.sin(theta_ref - th), math.cos(theta_ref - th))
        u_t = float(np.clip(2.0 * err - 2.5 * om, -2.0, 2.0))
        return np.array([u_f, u_t]), ControlInfo(status="ok")
