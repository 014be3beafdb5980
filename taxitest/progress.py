"""A one-line progress bar on a terminal, and nothing at all when the output is not a terminal."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, total: float, label: str = "", stream=None, width: int = 30):
        self.total = max(total, 1e-9)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._last = 0.0

    @staticmethod
    def wanted(stream=None) -> bool:
        stream = stream or sys.stderr
        return hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, t: float):
        now = time.monotonic()
        if now - self._last < 0.1:
            return
        self._last = now
        frac = min(1.0, t / self.total)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}%  t = {t:7.1f} s")
        self.stream.flush()

    def close(self):
        self.stream.write("\r" + " " * (self.width + len(self.label) + 30) + "\r")
        self.stream.flush()
