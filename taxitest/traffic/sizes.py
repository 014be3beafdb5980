"""Safety distances between pairs of vehicles from their sizes.

Each vehicle is bounded by a disc about its tracked point (an aircraft's main-gear midpoint, a ground
vehicle's centre). For an aircraft the radius is half the diagonal of its wingspan × length rectangle:
exact for a rectangular footprint whose tracked point sits at its middle, and conservative for real
aircraft, whose footprints are not rectangles (c172p: main gear 2.5 m behind the nose of 8.2 m, farthest
point the tail at 5.7 m, radius 6.8 m; 737-300: main gear 16.5 m behind the nose of 33.4 m, farthest point
the tail at 16.9 m, radius 22.1 m). Two discs kept apart by a clearance keep the footprints apart by at least
that clearance, so the pair's safe distance Δ [m] between tracked points is r_a + r_b + clearance.
"""

from __future__ import annotations

import math

DEFAULT_CLEARANCE_M = 3.0  # ICAO Annex 14 3.13.6 stand clearance for code A and B aircraft [m]


def aircraft_radius(wingspan_m: float, length_m: float) -> float:
    """Radius [m] of the disc about the tracked point that bounds an aircraft's footprint."""
    return 0.5 * math.hypot(wingspan_m, length_m)


def vehicle_radius(length_m: float, width_m: float) -> float:
    """Radius [m] of the disc about a ground vehicle's centre that bounds its footprint."""
    return 0.5 * math.hypot(length_m, width_m)


def pair_safe_distance(radius_a: float, radius_b: float, clearance_m: float = DEFAULT_CLEARANCE_M) -> float:
    """Δ [m] between two tracked points: both bounding discs plus the clearance between them."""
    return radius_a + radius_b + clearance_m


def pair_key(a: str, b: str) -> str:
    """The name of a pair, the same whichever order the two come in: 'a~b' with the names sorted."""
    first, second = sorted((a, b))
    return f"{first}~{second}"
