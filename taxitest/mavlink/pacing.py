"""Pacing simulated time to the wall clock for live viewing (`--realtime [FACTOR]`).

A headless run uses no pacer and goes as fast as it can; pacing only sleeps, so it never changes
what a run computes.
"""

from __future__ import annotations

import time
from typing import Callable

from taxitest.errors import InputError


class Pacer:
    """Sleeps so that simulated time t advances at `factor` × wall time (2.0 = twice as fast as real).

    The wall clock is anchored at the first wait_until call. If the run falls behind (a slow step),
    it does not sleep, and it does not race to catch up later by more than `max_lag` [s] of wall time.
    """

    def __init__(
        self,
        factor: float = 1.0,
        *,
        max_lag: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        if not (factor > 0.0) or factor == float("inf"):
            raise InputError(f"--realtime factor {factor!r}: expected a positive number")
        self.factor = float(factor)
        self.max_lag = max_lag
        self._clock = clock
        self._sleep = sleep
        self._anchor: tuple[float, float] | None = None  # (wall time, simulated time) [s]

    def wait_until(self, t_sim: float) -> None:
        """Return when the wall clock has reached simulated time t_sim [s]."""
        now = self._clock()
        if self._anchor is None:
            self._anchor = (now, t_sim)
            return
        wall0, sim0 = self._anchor
        due = wall0 + (t_sim - sim0) / self.factor
        if due > now:
            self._sleep(due - now)
        elif now - due > self.max_lag:
            self._anchor = (now, t_sim)  # fell far behind: re-anchor instead of bursting
