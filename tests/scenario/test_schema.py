"""Scenario files are read strictly: every mistake is one line naming the file and the dotted key."""

import copy
import math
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
    assert s.controller.kind == "mpc_cbf" and s.controller.w == 8.0 and s.controller.options.alpha_ref == (10.0, 10.0)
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
    assert "controller.w" in message and "out of range" in message and "a number from 0.01 to 100" in message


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
    assert s.controller.options.horizon == 33 and s.route.speed == 2.5 and s.obstacles[0].offset == 4.0
    with pytest.raises(InputError, match="controller.horizn"):
        load_scenario(path, ["controller.horizn=3"])


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[route\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scenario(bad)


# Every number a scenario can hold, each given a valid value: the checks below try nonsense in each.
FULL = {
    "name": "full", "airport": "KLAF", "duration": 100.0, "seed": 3, "goal_tolerance": 3.0,
    "route": {"line": [[-1122.8, 174.5], [-1024.3, 157.2]], "speed": 3.0, "turn_radius": 5.0, "max_turn_deg": 90.0,
              "max_lateral_accel": 0.5, "decel": 0.3, "sample_dt": 0.1},
    "controller": {"rate_hz": 10.0, "w": 8.0, "alpha_ref": [10.0, 10.0], "alpha_obs": [10.0, 10.0], "horizon": 20,
                   "q_diag": [1e3] * 6, "r_diag": [1e3] * 2, "gamma": 0.2, "slack_weight": 1e6, "observer_gain": 0.3,
                   "obstacle_margin": 0.5, "sqp_iterations": 3, "sqp_tolerance": 1e-3},
    "plant": {"rate_hz": 100.0},
    "disturbance": {"force": [-1.5, 0.0], "wind_speed": 0.0, "wind_from_deg": 90.0},
    "obstacles": [{"at_sample": 10, "offset": 9.0, "velocity": [0.5, 0.0], "safe_distance": 10.0},
                  {"at_distance": 20.0}, {"xy": [-1000.0, 150.0]}, {"latlon": [40.41, -86.93]}],
    "model": {"mass": 1.0, "yaw_inertia": 1.0, "friction": 0.3, "force_min": -3.0, "force_max": 3.0,
              "torque_min": -10.0, "torque_max": 10.0, "max_yaw_rate": 1.0, "max_speed": 10.0},
}


def _numeric_leaves(value, path=()):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numeric_leaves(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _numeric_leaves(v, path + (i,))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path


def _with(path, new, full=None):
    data = copy.deepcopy(FULL if full is None else full)
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = new
    return data


def _dotted(path) -> str:
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


# and the PID-CBF controller's own numbers, on the same scenario
FULL_PID = {**FULL, "controller": {"type": "pid_cbf", "rate_hz": 10.0, "w": 8.0, "alpha_ref": [10.0, 10.0],
                                   "alpha_obs": [10.0, 10.0], "obstacle_margin": 0.5,
                                   "pid": {k: 1.0 for k in ("k_s", "k_a", "k_pf", "k_if", "k_al", "k_t", "k_pt",
                                                            "k_dt")}}}
LEAVES = list(_numeric_leaves(FULL))
PID_LEAVES = [p for p in _numeric_leaves(FULL_PID) if p[0] == "controller"]


def test_the_full_scenario_is_valid():
    s = parse_scenario(FULL, "s.toml")
    assert len(s.obstacles) == 4 and s.controller.obstacle_margin == 0.5 and len(LEAVES) > 55
    assert parse_scenario(FULL_PID, "s.toml").controller.options.pid.k_dt == 1.0 and len(PID_LEAVES) == 15


@pytest.mark.parametrize("nonsense", [math.nan, math.inf, -math.inf, 1e30, -1e30, True])
def test_every_number_refuses_nan_infinity_huge_values_and_booleans(nonsense):
    for full, path in [(FULL, p) for p in LEAVES] + [(FULL_PID, p) for p in PID_LEAVES]:
        message = _error(_with(path, nonsense, full))
        key = _dotted(path)
        # the error names the key itself, or (for a pair's element or bound order) its list or table
        assert key in message or key.rsplit("[", 1)[0] in message, (key, message)


def test_airport_is_required():
    data = dict(MINIMAL)
    del data["airport"]
    assert "key airport: missing" in _error(data)


@pytest.mark.parametrize("line, words", [
    ([[0.0, 0.0], [0.01, 0.0]], "0.01 m long"),
    ([[0.0, 0.0], [1e12, 0.0]], "route.line[1][0]"),
    ([[True, 0.0], [100.0, 0.0]], "boolean"),
    ([[0.0, 0.0]], "expected [[x0, y0], [x1, y1]]"),
])
def test_route_line_must_be_a_real_stretch_of_the_airport(line, words):
    assert words in _error({**MINIMAL, "route": {"line": line}})


def test_obstacle_count_speed_and_position_bounds():
    many = [{"xy": [0.0, float(i)]} for i in range(51)]
    assert "51 obstacles are too many" in _error({**MINIMAL, "obstacles": many})
    fast = [{"xy": [0.0, 0.0], "velocity": [80.0, 80.0]}]
    assert "m/s; expected at most 100" in _error({**MINIMAL, "obstacles": fast})
    assert "|lat| ≤ 90" in _error({**MINIMAL, "obstacles": [{"latlon": [91.0, 0.0]}]})


def test_a_run_too_long_for_its_log_is_refused():
    message = _error({**MINIMAL, "duration": 14000.0, "controller": {"rate_hz": 100.0}, "plant": {"rate_hz": 100.0}})
    assert "key duration" in message and "control steps" in message


def test_names_must_be_printable_text():
    assert "control character" in _error({**MINIMAL, "name": "a\x00b"})
    assert "is empty" in _error({**MINIMAL, "name": "  "})
    assert "too long" in _error({**MINIMAL, "name": "x" * 201})


def test_set_errors_name_the_flag_not_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('airport = "KLAF"\n[route]\nfrom = "A"\nto = "B"\n[[obstacles]]\nat_sample = 10\n')
    for item, key in (("controller.horizon=abc", "controller.horizon"),
                      ("obstacles[0].safe_distance=nan", "obstacles[0].safe_distance"),
                      ("controller={horizon=0}", "controller.horizon"), ("plant.rate_hz=33", "plant.rate_hz")):
        with pytest.raises(InputError) as info:
            load_scenario(path, [item])
        assert str(info.value).startswith(f"--set {item}: key {key}"), str(info.value)
    with pytest.raises(InputError, match="nest 40 deep"):
        load_scenario(path, ["controller.horizon=" + "[" * 40 + "]" * 40])
    with pytest.raises(InputError, match="expected dotted.key=value"):
        load_scenario(path, ["..=3"])


@pytest.mark.parametrize(
    "controller, words",
    [
        ({"solver": "gurobi"}, ["controller.solver", "'clarabel'", "'ipopt'"]),
        ({"sqp_iterations": 0}, ["controller.sqp_iterations", "out of range", "from 1 to 100"]),
        ({"sqp_iterations": 10**9}, ["controller.sqp_iterations", "out of range", "from 1 to 100"]),
        ({"sqp_iterations": 2.5}, ["controller.sqp_iterations", "integer"]),
        ({"sqp_tolerance": -1.0}, ["controller.sqp_tolerance", "from 0 to 1000"]),
        ({"sqp_tolerance": float("inf")}, ["controller.sqp_tolerance", "not finite"]),
        ({"sqp_tolerance": float("nan")}, ["controller.sqp_tolerance", "not a number"]),
        ({"solver": "ipopt", "sqp_iterations": 3}, ["controller.sqp_iterations", "clarabel"]),
        ({"type": "pid_cbf", "solver": "ipopt"}, ["controller.solver", "mpc_cbf"]),
    ],
)
def test_solver_keys_are_checked(controller, words):
    message = _error({**MINIMAL, "controller": controller})
    for word in words:
        assert word in message, (word, message)


def test_expect_key():
    assert parse_scenario(MINIMAL, "s.toml").expect == "safe"
    s = parse_scenario({**MINIMAL, "expect": "no_goal"}, "s.toml")
    assert s.expect == "no_goal" and s.resolved["expect"] == "no_goal"
    assert s.resolved["controller"]["solver"] == "clarabel" and s.resolved["controller"]["sqp_iterations"] == 1
    message = _error({**MINIMAL, "expect": "ok"})
    assert "key expect" in message and "'unsafe'" in message


MPC_FILE = (
    'airport = "KLAF"\n[route]\nfrom = "A"\nto = "B"\n'
    '[controller]\ntype = "mpc_cbf"\nhorizon = 7\nq_diag = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\nalpha_ref = [4.0, 5.0]\n'
    'w = 6.0\n'
)


def test_a_set_of_the_type_leaves_out_the_files_options_of_the_old_type_and_says_so(tmp_path):
    """The retype rule: --set controller.type=pid_cbf over an MPC file neither refuses the run nor applies the
    MPC's horizon and Q; the keys both types have (w, alpha_ref) carry over; the resolved scenario holds no MPC key."""
    path = tmp_path / "s.toml"
    path.write_text(MPC_FILE)
    with pytest.warns(UserWarning) as caught:
        s = load_scenario(path, ["controller.type=pid_cbf"])
    (warning,) = [str(w.message) for w in caught]
    assert "--set controller.type=pid_cbf" in warning and "controller.horizon, controller.q_diag" in warning
    assert "alpha_ref" not in warning and '"mpc_cbf"' in warning and '"pid_cbf"' in warning
    assert s.controller.kind == "pid_cbf" and s.controller.w == 6.0 and s.controller.options.alpha_ref == (4.0, 5.0)
    assert not {"horizon", "q_diag", "r_diag", "solver"} & set(s.resolved["controller"])
    again = parse_scenario(tomllib.loads(dumps(s.resolved)), "s.toml")  # the resolved scenario reruns as it ran
    assert again.controller == s.controller


def test_an_option_of_the_old_type_given_with_the_new_type_is_refused_naming_both(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(MPC_FILE)
    with pytest.raises(InputError) as info, pytest.warns(UserWarning, match="controller.q_diag"):
        load_scenario(path, ["controller.type=pid_cbf", "controller.horizon=3"])
    message = str(info.value)
    assert message.startswith("--set controller.horizon=3: key controller.horizon:")
    assert '"mpc_cbf"' in message and '"pid_cbf"' in message


def test_a_file_with_another_types_option_stays_refused_whatever_is_set(tmp_path):
    """The rule leaves out only what a type change replaced: a PID file that says horizon is wrong on its own, and
    a --set of its own type, or of another key, does not excuse it."""
    path = tmp_path / "s.toml"
    path.write_text(MPC_FILE.replace('type = "mpc_cbf"', 'type = "pid_cbf"'))
    for flags in ([], ["controller.type=pid_cbf"], ["controller.w=5"]):
        with pytest.raises(InputError, match=f"{path}: key controller.horizon: is an option of controller.type = "
                                             '"mpc_cbf", not of "pid_cbf"'):
            load_scenario(path, flags)


def test_a_set_back_to_mpc_leaves_out_the_pid_gains(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('airport = "KLAF"\n[route]\nfrom = "A"\nto = "B"\n[controller]\ntype = "pid_cbf"\n'
                    '[controller.pid]\nk_s = 2.0\n')
    with pytest.warns(UserWarning, match="controller.pid"):
        s = load_scenario(path, ["controller.type=mpc_cbf"])
    assert s.controller.kind == "mpc_cbf" and "pid" not in s.resolved["controller"]


def test_a_whole_table_given_by_a_flag_is_checked_as_given(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(MPC_FILE)
    with pytest.raises(InputError, match='controller.horizon: is an option of controller.type = "mpc_cbf"'):
        load_scenario(path, ['controller={type = "pid_cbf", horizon = 3}'])


def test_a_set_of_a_traffic_entrys_type_leaves_out_its_own_tables_old_options(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(MPC_FILE + '[[traffic]]\nname = "b"\nfrom = "C"\nto = "D"\n[traffic.controller]\nhorizon = 30\n'
                    'w = 5.0\n')
    assert load_scenario(path).traffic.aircraft[0].controller.options.horizon == 30
    with pytest.warns(UserWarning, match=r"--set traffic\[0\].controller.type=pid_cbf: the file's "
                                         r"traffic\[0\].controller.horizon"):
        s = load_scenario(path, ["traffic[0].controller.type=pid_cbf"])
    b = s.traffic.aircraft[0].controller
    assert b.kind == "pid_cbf" and b.w == 5.0 and s.controller.kind == "mpc_cbf" and s.controller.options.horizon == 7
