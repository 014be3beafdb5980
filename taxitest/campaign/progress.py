"""A one-line campaign progress bar on a terminal: done / failed / ETA. Nothing when not a terminal."""

from __future__ import annotations

import sys
import time

from taxitest.progress import ProgressBar


class CampaignProgress:
    def __init__(self, total: int, label: str, stream=None, width: int = 24):
        self.total = max(total, 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.enabled = ProgressBar.wanted(self.stream)
        self._start = time.monotonic()
        self._shown = 0

    def update(self, done: int, failed: int) -> None:
        if not self.enabled:
            return
        frac = min(1.0, done / self.total)
        filled = int(round(frac * self.width))
        elapsed = time.monotonic() - self._start
        eta = elapsed / done * (self.total - done) if done else None
        text = (
            f"\r{self.label} [{'#' * filled}{'-' * (self.width - filled)}] {done}/{self.total} done, "
            f"{failed} failed, ETA {format_duration(eta)}"
        )
        self._shown = max(self._shown, len(text))
        self.stream.write(text)
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()


def format_duration(seconds: float | None) -> str:
    if seconds is None:
        return "--"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"
