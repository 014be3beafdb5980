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

    def evaluate(self, t, p):
        """At times t [s] (k,) and positions p [m] (k, 2): h_ref [m²], the smallest h_obs [m²] (+inf
        without obstacles), each of shape (k,), and the reference sampled at t."""
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        ref = self.reference.sample(t)
        err2 = np.sum((p - ref.p) ** 2, axis=-1)
        h_ref = 0.5 * (self.w**2 - err2)
        h_obs = np.full(t.shape, np.inf)
        for ob in self.obstacles:
            d2 = np.sum((p - ob.position(t)) ** 2, axis=-1)
            h_obs = np.minimum(h_obs, 0.5 * (d2 - ob.safe_distance**2))
        return h_ref, h_obs, ref
