"""Package data, not code: installed as taxitest.bundled.airports (see taxitest/bundled/__init__.py)."""
