"""The traffic tables: defaults from the ego's tables, and one clear line for every bad value."""

import math

import pytest

from taxitest.errors import InputError
from taxitest.scenario import schema
from taxitest.toml_input import Table
from taxitest.traffic.schema import Parsers, parse_traffic

PARSERS = Parsers(schema._route, schema._controller, schema._plant, schema._model)

EGO = {
    "name": "x", "airport": "KLAF", "aircraft": "c172p",
    "route": {"from": "A", "to": "B", "speed": 4.0, "stop_at_end": True},
    "controller": {"type": "mpc_cbf", "horizon": 25, "w": 6.0},
    "plant": {"type": "jsbsim", "rate_hz": 120.0},
    "model": {"force_min": -0.5},
}


def parse(extra: dict):
    data = {**EGO, **extra}
    top = Table(data, "s.toml")
    return parse_traffic(top, data, "c172p", PARSERS)


def test_no_traffic_is_none():
    assert parse({}) is None


def test_an_entry_defaults_to_the_egos_tables():
    spec = parse({"traffic": [{"name": "b", "from": "C", "to": "D", "start_time": 12.0}]})
    b = spec.aircraft[0]
    assert (b.aircraft, b.start_time, b.cooperative) == ("c172p", 12.0, True)
    assert (b.route.start, b.route.goal, b.route.speed, b.route.stop_at_end) == ("C", "D", 4.0, True)
    assert (b.controller.options.horizon, b.controller.w, b.plant.kind, b.plant.rate_hz) == (25, 6.0, "jsbsim", 120.0)
    assert b.model == {"force_min": -0.5}  # the same aircraft: the ego's [model] overrides
    assert spec.coordination.resolution and spec.coordination.priority == ()
    assert spec.names == ["ego", "b"]


def test_own_tables_override_key_by_key_and_another_aircraft_gets_no_model_overrides():
    spec = parse({"traffic": [{"name": "big", "aircraft": "737", "nodes": ["C", "D"], "speed": 2.5,
                               "controller": {"horizon": 30}, "plant": {"type": "unicycle"}}]})
    big = spec.aircraft[0]
    assert big.route.nodes == ("C", "D") and big.route.start is None and big.route.speed == 2.5
    assert (big.controller.options.horizon, big.controller.w) == (30, 6.0)
    assert (big.plant.kind, big.plant.rate_hz) == ("unicycle", 100.0)  # the unicycle's own default rate
    assert big.model == {}


def test_vehicles_and_coordination():
    spec = parse({"vehicles": [{"name": "tug", "path": [[0, 0], [10, 0]], "speed": 2.0, "start_time": 5.0}],
                  "coordination": {"priority": ["tug", "ego"], "separation_m": 20.0, "pairs": {"ego~tug": 12.0}}})
    tug = spec.vehicles[0]
    assert (tug.path, tug.speed, tug.start_time, tug.length_m) == (((0.0, 0.0), (10.0, 0.0)), 2.0, 5.0, 6.0)
    c = spec.coordination
    assert c.priority == ("tug", "ego") and c.separation_m == 20.0 and c.pairs == (("ego~tug", 12.0),)


@pytest.mark.parametrize("extra, message", [
    ({"traffic": [{"name": "ego", "from": "C", "to": "D"}]}, r"traffic\[0\].name: 'ego' is already"),
    ({"traffic": [{"name": "a b", "from": "C", "to": "D"}]}, "not a usable name"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D"}, {"name": "b", "from": "C", "to": "D"}]},
     r"traffic\[1\].name: 'b' is already traffic\[0\]"),
    ({"traffic": [{"name": "b", "from": "C"}]}, r"traffic\[0\].to"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "start_time": -1.0}]}, "start_time"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "start_time": math.nan}]}, "start_time"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "start_time": math.inf}]}, "start_time"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "colour": "red"}]}, r"unknown key traffic\[0\].colour"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "controller": {"horizon": 0}}]},
     r"traffic\[0\].controller.horizon"),
    ({"traffic": [{"name": "b", "from": "C", "to": "D", "plant": {"rate_hz": 125.0}}]}, "whole multiple"),
    ({"vehicles": [{"name": "t", "speed": 2.0}]}, "exactly one of path, latlon, nodes or service_roads"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [0, 0]]}]}, r"vehicles\[0\].path\[1\]: repeats"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [math.nan, 0]]}]}, r"vehicles\[0\].path"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [1e9, 0]]}]}, "out of range"),
    ({"vehicles": [{"name": "t", "service_roads": "x.dat"}]}, "service_roads needs from and to"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]], "speed": 0.0}]}, r"vehicles\[0\].speed"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]], "speed": math.inf}]}, r"vehicles\[0\].speed"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]]}], "coordination": {"priority": ["zz"]}},
     "'zz' is neither"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]]}], "coordination": {"priority": "random"}},
     "first_come"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]]}], "coordination": {"pairs": {"ego-t": 3.0}}},
     "joined by '~'"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]]}], "coordination": {"pairs": {"ego~t": -3.0}}},
     r"pairs.ego~t"),
    ({"vehicles": [{"name": "t", "path": [[0, 0], [9, 0]]}], "coordination": {"separation_m": math.nan}},
     "separation_m"),
    ({"coordination": {"resolution": False}}, "without"),
])
def test_bad_traffic_is_one_line_naming_the_key(extra, message):
    with pytest.raises(InputError, match=message) as err:
        parse(extra)
    assert "\n" not in str(err.value) and str(err.value).startswith("s.toml")


def test_a_pair_is_the_same_pair_whichever_order_its_names_come_in():
    """"ego~b" and "b~ego" name one pair: a Δ given in either order is the pair's Δ (it was silently ignored
    unless the names came sorted, and the run was then judged against the sizes' smaller Δ)."""
    spec = parse({"traffic": [{"name": "b", "from": "C", "to": "D"}], "coordination": {"pairs": {"ego~b": 150.0}}})
    assert spec.coordination.pairs == (("b~ego", 150.0),)


def test_a_pair_given_twice_in_both_orders_is_refused():
    with pytest.raises(InputError, match=r"pairs.tug~ego: .*already given as \"ego~tug\"") as err:
        parse({"vehicles": [{"name": "tug", "path": [[0, 0], [9, 0]]}],
               "coordination": {"pairs": {"ego~tug": 50.0, "tug~ego": 1.0}}})
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("extra, message", [
    ({"traffic": [{"name": "b", "from": "C", "to": "D"}, {"name": "B", "from": "C", "to": "D"}]},
     r"traffic\[1\].name: 'B' is already traffic\[0\] \('b'"),
    ({"vehicles": [{"name": "EGO", "path": [[0, 0], [9, 0]]}]}, r"vehicles\[0\].name: 'EGO' is already the scenario's"),
])
def test_names_that_differ_only_in_case_are_refused(extra, message):
    """traffic/b.csv and traffic/B.csv are one file where file names ignore case (macOS, Windows): two logs
    would be written into it."""
    with pytest.raises(InputError, match=message) as err:
        parse(extra)
    assert "\n" not in str(err.value)


def test_an_entry_of_another_controller_type_inherits_only_the_keys_its_type_has():
    """The retype rule for traffic: a PID-CBF entry beside an MPC ego takes the ego's w, not its horizon; a horizon in
    the entry's own table is refused naming both types."""
    spec = parse({"traffic": [{"name": "b", "from": "C", "to": "D", "controller": {"type": "pid_cbf"}}]})
    b = spec.aircraft[0]
    assert b.controller.kind == "pid_cbf" and b.controller.w == 6.0 and not hasattr(b.controller.options, "horizon")
    with pytest.raises(InputError, match=r'traffic\[0\].controller.horizon: is an option of controller.type = '
                                         r'"mpc_cbf", not of "pid_cbf"'):
        parse({"traffic": [{"name": "b", "from": "C", "to": "D", "controller": {"type": "pid_cbf", "horizon": 5}}]})
