"""A controller and a plant added from outside: one module (tests/fixtures/plugins/taxitest_toys.py) and its entry
points, no edit to the runner, the schema or the build. The run is judged by a known answer: the toy PD law on the
progress (k_p = 1, k_d = 2: critically damped) starting 3 m/s behind a 3 m/s reference lags by e(t) = 3 t e^(−t),
at most 3/e m at t = 1 s, and arrives when the reference does."""

import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from taxitest import registry
from taxitest.errors import InputError
from taxitest.scenario.schema import load_scenario, parse_scenario

PLUGINS = Path(__file__).parent / "fixtures" / "plugins"
START, END = (-1122.8, 174.5), (-1024.3, 157.1)  # [m] on KLAF runway 10's centreline
TOY = {"airport": "KLAF", "duration": 60.0, "route": {"line": [list(START), list(END)], "speed": 3.0},
       "controller": {"type": "track"}, "plant": {"type": "rail"}}


@pytest.fixture
def toys(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    yield
    sys.modules.pop("taxitest_toys", None)


def test_the_toys_are_types_by_their_entry_points(toys):
    assert registry.controller_type("track").options.__name__ == "TrackOptions"
    assert "track" in registry.controller_types() and "rail" in registry.plant_types()
    assert "mpc_cbf" in registry.controller_types()


def test_the_schema_reads_a_new_types_table_by_its_options(toys):
    s = parse_scenario(TOY, "toy.toml")
    assert s.controller.options.k_p == 1.0 and s.plant.rate_hz == 50.0
    assert s.resolved["controller"]["k_d"] == 2.0 and s.resolved["plant"] == {"type": "rail", "rate_hz": 50.0}
    for table, values, words in [
        ("controller", {"k_p": 500.0}, ["toy.toml: key controller.k_p", "out of range"]),
        ("controller", {"k_p": math.nan}, ["controller.k_p"]),
        ("controller", {"horizon": 20}, ['controller.type = "mpc_cbf", not of "track"', "k_p, k_d"]),
        ("plant", {"rate_hz": 0.0}, ["plant.rate_hz", "out of range"]),
        ("controller", {"k_q": 1.0}, ["controller.k_q", "'k_p'"]),
    ]:
        data = {**TOY, table: {**TOY[table], **values}}
        with pytest.raises(InputError) as info:
            parse_scenario(data, "toy.toml")
        assert all(w in str(info.value) for w in words), (words, str(info.value))


def test_what_the_new_plant_does_not_apply_is_refused_naming_the_plants_that_do(toys):
    from taxitest.scenario.build import build_parts, build_plant

    s = parse_scenario({**TOY, "disturbance": {"force": [1.0, 0.0]}}, "toy.toml")
    with pytest.raises(InputError, match='disturbance.force: a constant force needs plant.type = "unicycle"'):
        build_plant(build_parts(s))


def test_a_set_of_the_new_type_over_an_mpc_file_leaves_the_mpc_options_out(toys, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('airport = "KLAF"\n[route]\nfrom = "A"\nto = "B"\n[controller]\nhorizon = 30\nw = 6.0\n')
    with pytest.warns(UserWarning, match="controller.horizon"):
        s = load_scenario(path, ["controller.type=track"])
    assert s.controller.kind == "track" and s.controller.w == 6.0


def test_a_run_of_the_new_controller_on_the_new_plant_meets_the_known_answer(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text('airport = "KLAF"\nduration = 60.0\n[route]\n'
                    f"line = [{list(START)}, {list(END)}]\nspeed = 3.0\n"
                    '[controller]\ntype = "track"\n[plant]\ntype = "rail"\n')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PLUGINS), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run([sys.executable, "-m", "taxitest", "run", str(path), "--out", str(tmp_path / "out"),
                             "--no-plots"], capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    length = math.dist(START, END)
    assert metrics["status"] == "reached_goal" and metrics["safe"]
    # arrives with the reference: at (L − goal_tolerance) / v_ref, to within a control step (the lag has decayed)
    assert metrics["time_to_goal_s"] == pytest.approx((length - 3.0) / 3.0, abs=0.1)
    # the largest lag 3/e m at t = 1 s, sampled at the 10 Hz control steps (and the hold between)
    assert 0.9 * 3 / math.e < metrics["max_tracking_error_m"] < 1.02 * 3 / math.e
    assert metrics["max_cross_track_m"] < 1e-9 and metrics["control_effort_torque"] == 0.0
    resolved = tomllib.loads((tmp_path / "out" / "scenario.toml").read_text())
    assert resolved["controller"]["type"] == "track" and resolved["controller"]["k_p"] == 1.0
    assert resolved["plant"] == {"type": "rail", "rate_hz": 50.0}


def test_a_broken_entry_point_breaks_only_the_scenarios_that_name_it(tmp_path, monkeypatch):
    (tmp_path / "broken-0.1.dist-info").mkdir()
    (tmp_path / "broken-0.1.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 0.1\n")
    (tmp_path / "broken-0.1.dist-info" / "entry_points.txt").write_text(
        "[taxitest.controllers]\nbroken = no_such_module_here:CONTROLLER\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(UserWarning, match="'broken': its entry point no_such_module_here:CONTROLLER cannot be loaded"):
        assert "broken" not in registry.controller_types() and "mpc_cbf" in registry.controller_types()
    with pytest.raises(InputError, match="^toy.toml: key controller.type: controller type 'broken': its entry point"):
        parse_scenario({**TOY, "controller": {"type": "broken"}}, "toy.toml")
    assert parse_scenario({**TOY, "controller": {"type": "mpc_cbf"}, "plant": {"type": "unicycle"}}, "toy.toml")
