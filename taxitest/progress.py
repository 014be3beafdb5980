"""A one-line progress bar on a terminal, and nothing at all when the output is not a terminal.

It measures route progress: the arc length s [m] of the aircraft's nearest point on the reference,
against the route's length, with an estimate of the wall time left from the pace so far. On arrival it
shows 100 %; when a run stops early it stays where the run stopped. The line is kept when the bar ends.
"""

from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, length: float, label: str = "", stream=None, width: int = 30, clock=time.monotonic):
        self.length = max(float(length), 1e-9)  # [m] of the route
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._clock = clock
        self._start = clock()
        self._last = -1.0
        self._frac = 0.0
        self._t = 0.0

    @staticmethod
    def wanted(stream=None) -> bool:
        stream = stream or sys.stderr
        return hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, t: float, s: float):
        """At simulated time t [s] the aircraft is s [m] along the route."""
        self._t = t
        if s == s:  # not NaN
            self._frac = min(1.0, max(0.0, s / self.length))
        now = self._clock()
        if now - self._last < 0.1:
            return
        self._last = now
        self._draw(now, self._eta(now))

    def finish(self, arrived: bool):
        """The last state: 100 % on arrival, else where the run stopped; then a new line."""
        if arrived:
            self._frac = 1.0
        now = self._clock()
        self._draw(now, f"{'arrived' if arrived else 'stopped'} after {_clock_text(now - self._start)}")
        self.stream.write("\n")
        self.stream.flush()

    def _eta(self, now: float) -> str:
        elapsed = now - self._start
        if self._frac < 1e-3 or elapsed <= 0:
            return "ETA --:--"
        return f"ETA {_clock_text(elapsed * (1.0 - self._frac) / self._frac)}"

    def _draw(self, now: float, tail: str):
        filled = int(round(self._frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * self._frac:5.1f}%  t = {self._t:7.1f} s  {tail}\x1b[K")
        self.stream.flush()


def _clock_text(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
