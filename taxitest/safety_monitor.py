"""The safety conditions evaluated on the PLANT's states (not the controller's predictions).

h_ref = ½(w² − ‖p − p_ref(t)‖²) and h_o = ½(‖p − p_o(t)‖² − Δ_o²): the run is safe while both are ≥ 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from taxitest.obstacles import Obstacle


@dataclass(frozen=True)
class SafetyMonitor:
    reference: object  # taxitest.reference.Reference
    obstacles: Sequence[Obstacle]
    w: float  # corridor half-width [m]

    def evaluate(self, t: float, p: np.ndarray) -> tuple[float, float, float]:
        """(h_ref [m²], smallest h_obs [m²] (+inf without obstacles), distance to p_ref(t) [m]) at time t [s]."""
        ref = self.reference.sample(t)
        err = float(np.linalg.norm(p - ref.p))
        h_ref = 0.5 * (self.w**2 - err**2)
        h_obs = np.inf
        for ob in self.obstacles:
            d2 = float(np.sum((p - ob.position(t)) ** 2))
            h_obs = min(h_obs, 0.5 * (d2 - ob.safe_distance**2))
        return h_ref, h_obs, err
