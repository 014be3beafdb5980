"""Acceptance on KLAF: from every hangar and parking to each runway end and back, a route with no
U-turn and no turn beyond the aircraft's limit, whose reference trajectory can be built."""

import pytest

from taxitest.aircraft import load_aircraft
from taxitest.errors import InputError
from taxitest.routing import RoutePlanner, route_violations

pytestmark = pytest.mark.slow

# Stands a route cannot leave or reach (measured; a change here means the data or the rules changed).
# The c172p's spurs at Ship_Rmp, School_Pad and the FBO ramp join the network where no turn sequence
# within 120° at q = 12 m continues. Stands whose parked heading allows neither a forward exit nor a
# pushback (e.g. Hangars 18 and 19, parked facing 189° on importer-made spurs 117° and 97° off it) are
# left with a pivot or a tow-out, listed and not simulated.
UNICYCLE_UNREACHABLE: set[str] = set()
C172P_UNREACHABLE = {"Ship_Rmp", "School_Pad", "FBO Purdue Aviation 02", "FBO Purdue Aviation 03"}


def _all_routes(aircraft_name):
    from taxitest.airport.loading import load_airport

    airport = load_airport("KLAF")
    ac = load_aircraft(aircraft_name)
    planner = RoutePlanner(airport, ac.routing.turn_radius_m, ac.routing.max_turn_deg)
    ends = [f"RWY {e.ident}" for rw in airport.runways for e in rw.ends]
    routes, failed = [], set()
    for stand in airport.stands():
        for end in ends:
            for a, b in ((stand.name, end), (end, stand.name)):
                try:
                    routes.append(planner.plan(a, b))
                except InputError as exc:
                    assert repr(a) in str(exc) and repr(b) in str(exc) and "no feasible route" in str(exc)
                    failed.add(stand.name)
    return planner, routes, failed


def _check(planner, route):
    taxi = route.taxi_nodes
    assert all(x != z for x, z in zip(taxi[:-2], taxi[2:])), "U-turn"
    assert route.max_turn_taken_deg <= planner.max_turn_deg + 1e-9
    assert route_violations(planner.net, taxi, planner.turn_radius_m, planner.max_turn_deg) == []
    ref = route.reference(3.0)
    assert ref.length <= route.length_m + 1e-6


@pytest.mark.parametrize("name,unreachable", [("unicycle", UNICYCLE_UNREACHABLE), ("c172p", C172P_UNREACHABLE)])
def test_every_stand_reaches_every_runway_end_and_back(name, unreachable):
    planner, routes, failed = _all_routes(name)
    assert failed == unreachable
    for route in routes:
        _check(planner, route)


def test_737_routes_where_it_fits_are_feasible():
    planner, routes, failed = _all_routes("737")
    assert len(routes) > 250
    for route in routes:
        _check(planner, route)
