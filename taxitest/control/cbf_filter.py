"""The paper's PID-CBF safety filter: min ½‖u − u_nom‖² s.t. every HOCBF condition and the input bounds.

Each HOCBF condition is a_F u_F + b ≥ 0 with no u_τ term, so the QP separates: u_τ is the nominal
torque clipped to its bounds, and u_F is the projection of the nominal force onto an interval
(the intersection of the half-lines a_F u_F ≥ −b with [force_min, force_max]). This closed form is
the exact QP solution.

Infeasible policy (never silent): when the interval is empty, u_F is chosen in the bounds to
minimise the total violation Σ max(0, −(a_F u_F + b)) (ties: nearest to the nominal force), and
the step is reported feasible=False, status "infeasible_least_violation", slack_applied = the largest
remaining violation [m²/s²] (the filter certifies the applied command alone: no prediction, slack 0).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from taxitest.barriers import DiscBarrier
from taxitest.dynamics import ModelParams
from taxitest.interfaces import ControlInfo

_EPS = 1e-12


class CbfFilter:
    """certify(x, u_nominal, t) -> (u, ControlInfo): the safe command nearest to u_nominal at time t [s]."""

    def __init__(self, model: ModelParams, barriers: Sequence[DiscBarrier], *, active_tol: float = 1e-6):
        self.model = model
        self.barriers = list(barriers)
        self.active_tol = float(active_tol)

    def certify(self, x, u_nominal, t: float) -> tuple[np.ndarray, ControlInfo]:
        m = self.model
        x = np.asarray(x, dtype=float)
        u_nom = np.asarray(u_nominal, dtype=float).reshape(2)
        torque = float(np.clip(u_nom[1], m.torque_min, m.torque_max))
        coef = np.zeros(len(self.barriers))
        offset = np.zeros(len(self.barriers))
        for j, barrier in enumerate(self.barriers):
            a, b = barrier.condition(x, t, m)
            coef[j], offset[j] = a[0], b
        low, high = float(m.force_min), float(m.force_max)
        for a_f, b in zip(coef, offset):
            if a_f > _EPS:
                low = max(low, -b / a_f)
            elif a_f < -_EPS:
                high = min(high, -b / a_f)
            elif b < 0.0:
                low, high = np.inf, -np.inf  # no force can meet this row
        if low <= high:
            force = float(np.clip(u_nom[0], low, high))
            status, feasible, slack = "ok", True, 0.0
        else:
            force = _least_violation(coef, offset, m.force_min, m.force_max, u_nom[0])
            status, feasible = "infeasible_least_violation", False
            slack = float(np.max(np.maximum(0.0, -(coef * force + offset))))
        u = np.array([force, torque])
        values = coef * force + offset
        active = tuple(b.name for b, v in zip(self.barriers, values) if v <= self.active_tol * (1 + abs(v)))
        info = ControlInfo(status=status, feasible=feasible, slack=0.0, slack_applied=slack, active=active,
                           correction=float(np.linalg.norm(u - u_nom)))
        return u, info


def _least_violation(coef, offset, low: float, high: float, nominal: float) -> float:
    """The force in [low, high] minimising Σ max(0, −(a u + b)); convex piecewise linear, so a breakpoint."""
    candidates = [low, high, float(np.clip(nominal, low, high))]
    candidates += [float(-b / a) for a, b in zip(coef, offset) if abs(a) > _EPS and low <= -b / a <= high]
    candidates = np.array(candidates)
    violation = np.maximum(0.0, -(np.outer(candidates, coef) + offset)).sum(axis=1)
    best = violation <= violation.min() + 1e-12
    picks = candidates[best]
    return float(picks[np.argmin(np.abs(picks - nominal))])
