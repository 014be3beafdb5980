"""The project's own airports and aircraft as package data.

taxitest.bundled.airports and taxitest.bundled.aircraft are the repository's top-level folders
airports/ and aircraft/, mapped into the package by setup.py (package_dir), so that they stay where
people see and edit them and still install with the wheel. Read them through taxitest.resources.
"""
