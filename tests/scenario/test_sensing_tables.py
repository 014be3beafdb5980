"""[sensors], [actuation], [surface], [loading]: strict reading, one-line errors, resolved round trip."""

import math
import tomllib

import pytest

from taxitest.errors import InputError
from taxitest.scenario.schema import parse_scenario
from taxitest.scenario.toml_writer import dumps

BASE = {"airport": "KLAF", "route": {"line": [[0.0, 0.0], [100.0, 0.0]]}}


def _parse(**tables):
    return parse_scenario({**BASE, **tables}, "s.toml")


def test_defaults_are_todays_behaviour():
    s = _parse()
    assert s.sensors.perfect and s.actuation.is_identity and s.surface.is_dry_default and s.loading.is_default


def test_keys_are_read_in_their_units():
    s = _parse(sensors={"type": "noisy", "estimator": "none", "gnss_sigma_m": 0.5, "gnss_rate_hz": 5.0,
                        "gnss_latency_s": 0.1, "heading_sigma_deg": 1.0},
               actuation={"delay_s": 0.2, "steer_rate_deg_s": 20.0},
               surface={"condition": "wet"}, loading={"payload_kg": 80.0, "payload_forward_m": 0.5})
    assert s.sensors.estimator == "none" and s.sensors.gnss_latency == 0.1
    assert s.sensors.heading_sigma == pytest.approx(math.radians(1.0))
    assert s.actuation.delay_s == 0.2 and s.actuation.steer_rate_deg_s == 20.0 and math.isinf(s.actuation.brake_rate)
    assert s.surface.factor == 0.5 and s.loading.payload_kg == 80.0


@pytest.mark.parametrize(
    "tables, key",
    [
        ({"sensors": {"type": "noisy", "gnss_sigma_m": float("nan")}}, "sensors.gnss_sigma_m"),
        ({"sensors": {"type": "noisy", "gnss_sigma_m": float("inf")}}, "sensors.gnss_sigma_m"),
        ({"sensors": {"type": "noisy", "gnss_sigma_m": -1.0}}, "sensors.gnss_sigma_m"),
        ({"sensors": {"type": "noisy", "gnss_rate_hz": 0.0}}, "sensors.gnss_rate_hz"),
        ({"sensors": {"type": "noisy", "gnss_latency_s": 1e9}}, "sensors.gnss_latency_s"),
        ({"sensors": {"type": "noisy", "estimator": "ukf"}}, "sensors.estimator"),
        ({"sensors": {"gnss_sigma_m": 2.0}}, "sensors.gnss_sigma_m"),  # perfect sensors would ignore it
        ({"sensors": {"type": "noisy", "gnss_sigma": 2.0}}, "sensors.gnss_sigma"),  # typo: nearest key named
        ({"actuation": {"delay_s": float("nan")}}, "actuation.delay_s"),
        ({"actuation": {"delay_s": -0.1}}, "actuation.delay_s"),
        ({"actuation": {"brake_rate": float("inf")}}, "actuation.brake_rate"),
        ({"surface": {"condition": "slush"}}, "surface.condition"),
        ({"surface": {"friction_factor": 0.0}}, "surface.friction_factor"),
        ({"surface": {"condition": "wet", "friction_factor": 0.4}}, "surface.friction_factor"),
        ({"surface": {"regions": [{"condition": "icy"}]}}, "surface.regions[0].center"),
        ({"surface": {"regions": [{"condition": "icy", "center": [[0.0, 0.0]]}]}}, "surface.regions[0].radius_m"),
        ({"surface": {"regions": [{"center": [[0.0, 0.0]], "radius_m": 5.0}]}}, "surface.regions[0].condition"),
        (
            {"surface": {"regions": [{"condition": "icy", "polygon": [[0, 0], [1, 1], [2, 2]]}]}},
            "surface.regions[0].polygon",
        ),
        (
            {"surface": {"regions": [{"condition": "icy", "center": [[float("nan"), 0.0]], "radius_m": 5.0}]}},
            "surface.regions[0].center",
        ),
        ({"loading": {"payload_kg": -5.0}}, "loading.payload_kg"),
        ({"loading": {"payload_forward_m": 2.0}}, "loading.payload_forward_m"),
        ({"loading": {"fuel_fraction": 1.5}}, "loading.fuel_fraction"),
    ],
)
def test_bad_values_are_one_line_naming_the_key(tables, key):
    with pytest.raises(InputError) as exc:
        _parse(**tables)
    message = str(exc.value)
    assert message.startswith("s.toml: ") and key in message and "\n" not in message


def test_the_resolved_scenario_reads_back_the_same():
    s = _parse(sensors={"type": "noisy", "gnss_sigma_m": 0.7}, actuation={"delay_s": 0.1},
               surface={"condition": "dry", "regions": [
                   {"name": "ice", "condition": "icy", "center": [[10.0, 2.0]], "radius_m": 5.0},
                   {"name": "wet strip", "friction_factor": 0.4, "polygon_latlon": [[40.41, -86.93], [40.42, -86.93],
                                                                                    [40.42, -86.94]]}]},
               loading={"fuel_fraction": 0.5})
    again = parse_scenario(tomllib.loads(dumps(s.resolved)), "resolved.toml")
    assert (again.sensors, again.actuation, again.surface, again.loading) == (
        s.sensors,
        s.actuation,
        s.surface,
        s.loading,
    )
