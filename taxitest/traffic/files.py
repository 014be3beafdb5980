"""The files a traffic run writes into a results folder beside a one-aircraft run's, and their clearing:
every run clears them, so this stays light (a one-aircraft run imports nothing else of taxitest.traffic)."""

from __future__ import annotations

TRAFFIC_FILES = ("separation.csv", "traffic_map.png", "separation.png")


def clear_traffic(folder) -> None:
    """Remove the traffic files an earlier run left in a results folder (any run calls this)."""
    folder.clear(TRAFFIC_FILES)
    traffic_dir = folder.path / "traffic"
    if traffic_dir.is_dir():
        for old in traffic_dir.glob("*.csv"):  # an earlier run's aircraft must not pass for this one's
            old.unlink(missing_ok=True)
