"""Obstacles as points that move at constant velocity, each with its safe distance Δ."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Obstacle:
    """p0: position at t = 0 [m]; velocity [m/s]; safe_distance Δ [m] the aircraft must keep."""

    name: str
    p0: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    safe_distance: float = 10.0

    def position(self, t) -> np.ndarray:
        """Position [m] at time t [s]; t may be an array (returns shape (len(t), 2))."""
        t = np.asarray(t, dtype=float)
        return np.asarray(self.p0) + np.multiply.outer(t, np.asarray(self.velocity))

    def velocity_at(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.broadcast_to(np.asarray(self.velocity, dtype=float), t.shape + (2,)).copy()

    def acceleration_at(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.zeros(t.shape + (2,))
