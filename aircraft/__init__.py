"""Package data, not code: installed as taxitest.bundled.aircraft (see taxitest/bundled/__init__.py)."""
