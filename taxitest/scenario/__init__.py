"""Scenario files (TOML): strict loading with every default filled in, and building the run's parts."""

from taxitest.scenario.schema import Scenario, load_scenario

__all__ = ["Scenario", "load_scenario"]
