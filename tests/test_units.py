"""The units of the edges, against their definitions (not against the constants themselves)."""

import pytest

from taxitest.units import FT, G0, INCH, KT, LB, LBF


def test_units_are_their_definitions():
    assert FT == 0.3048 and 12 * INCH == pytest.approx(FT, rel=1e-15)  # the international foot and inch (1959)
    assert KT * 3600.0 == pytest.approx(1852.0, rel=1e-15)  # one nautical mile per hour
    assert LB == 0.45359237 and G0 == 9.80665
    assert LBF == LB * G0 == 4.4482216152605


def test_round_trips_are_exact_enough_for_the_edges():
    assert 1000.0 / FT * FT == pytest.approx(1000.0, rel=1e-15)
    assert 60 * KT == pytest.approx(30.8667, abs=1e-4)  # the ground overspeed limit [m/s]
