"""Scenario files are read strictly: every mistake is one line naming the file and the dotted key."""

import tomllib

import pytest

from taxitest.errors import InputError
from taxitest.scenario.schema import load_scenario, parse_scenario
from taxitest.scenario.toml_writer import dumps

MINIMAL = {"airport": "KLAF", "route": {"from": "Hangar 05", "to": "RWY 28"}}


def _error(data) -> str:
    with pytest.raises(InputError) as info:
        parse_scenario(data, "s.toml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("s.toml: ")
    return message


def test_defaults_are_filled_in_and_written_back():
    s = parse_scenario(MINIMAL, "s.toml")
    assert s.controller.kind == "mpc_cbf" and s.controller.w == 8.0 and s.controller.alpha_ref == (10.0, 10.0)
    assert s.plant.kind == "unicycle" and s.plant.rate_hz == 100.0
    again = parse_scenario(tomllib.loads(dumps(s.resolved)), "s.toml")
    assert again.resolved == s.resolved


def test_typo_names_the_nearest_key():
    message = _error({**MINIMAL, "route": {"from": "A", "to": "B", "sped": 3.0}})
    assert "route.sped" in message and "'speed'" in message


def test_unknown_section_key_lists_valid_choices():
    message = _error({**MINIMAL, "controller": {"kind": "mpc_cbf"}})
    assert "controller.kind" in message


def test_wrong_type():
    message = _error({**MINIMAL, "controller": {"horizon": "twenty"}})
    assert "controller.horizon" in message and "integer" in message


def test_out_of_range_value():
    message = _error({**MINIMAL, "controller": {"w": -1.0}})
    assert "controller.w" in message and "out of range" in message and "0.01 to 100" in message


def test_bad_choice_lists_the_valid_ones():
    message = _error({**MINIMAL, "plant": {"type": "xplane"}})
    assert "plant.type" in message and "'unicycle'" in message and "'jsbsim'" in message


def test_missing_route():
    assert "route" in _error({"airport": "KLAF"})


def test_route_needs_exactly_one_form():
    assert "exactly one" in _error({**MINIMAL, "route": {"from": "A", "to": "B", "line": [[0, 0], [1, 0]]}})
    assert "from and to go together" in _error({**MINIMAL, "route": {"from": "A"}})


def test_obstacle_needs_one_placement():
    message = _error({**MINIMAL, "obstacles": [{"xy": [1.0, 2.0], "at_sample": 3}]})
    assert "obstacles[0]" in message


def test_obstacle_key_typo():
    message = _error({**MINIMAL, "obstacles": [{"at_sample": 3, "ofset": 9.0}]})
    assert "obstacles[0].ofset" in message and "'offset'" in message


def test_plant_rate_must_be_multiple_of_control_rate():
    message = _error({**MINIMAL, "plant": {"rate_hz": 105.0}})
    assert "plant.rate_hz" in message


def test_overrides_apply_before_checking(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('airport = "KLAF"\n[route]\nfrom = "A"\nto = "B"\n[[obstacles]]\nat_sample = 10\n')
    s = load_scenario(path, ["controller.horizon=33", "route.speed=2.5", "obstacles[0].offset=4"])
    assert s.controller.horizon == 33 and s.route.speed == 2.5 and s.obstacles[0].offset == 4.0
    with pytest.raises(InputError, match="controller.horizn"):
        load_scenario(path, ["controller.horizn=3"])


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[route\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scenario(bad)
