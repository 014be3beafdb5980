"""Attacks on the scenario's sensing tables and on --set that passed or misled before: values that would
silently not apply (a rate limit of the other plant, a delay shorter than a plant step, an ice patch
far from the airport), errors that blamed the file for a --set flag, and index forms of --set."""

import pytest

from taxitest.cli import main
from taxitest.scenario.schema import load_scenario

LINE = ('airport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\n')
JSBSIM = 'aircraft = "c172p"\n' + LINE + '[plant]\ntype = "jsbsim"\nrate_hz = 120.0\n'
ICE = JSBSIM + '[[surface.regions]]\nname = "ice"\ncondition = "icy"\ncenter = [[-1100.0, 170.0]]\nradius_m = 20.0\n'


def scenario_file(tmp_path, text: str) -> str:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


def check_error(capsys, path: str, *sets: str) -> str:
    """The one line of `run --check` with these --set flags; asserts exit 2 and no traceback."""
    argv = ["run", path, "--check"]
    for item in sets:
        argv += ["--set", item]
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("taxitest: error: ") and "Traceback" not in err, err
    return lines[0].removeprefix("taxitest: error: ")


# -- --set inside lists of lists ----------------------------------------------------------------------

@pytest.mark.parametrize("item, key", [
    ("surface.regions[0].center[0]=[1e300, 0.0]", "surface.regions[0].center[0][0]"),
    ("surface.regions[0].center[0]=[0.0, nan]", "surface.regions[0].center[0][1]"),
    ("surface.regions[0].center[0]=[true, 0.0]", "surface.regions[0].center[0][0]"),
    ("surface.regions[0].center[0][1]=inf", "surface.regions[0].center[0][1]"),
    ("surface.regions[0].center=[[1.0, 2.0, 3.0]]", "surface.regions[0].center[0]"),
])
def test_a_bad_region_coordinate_names_the_set_flag_and_the_coordinate(tmp_path, capsys, item, key):
    message = check_error(capsys, scenario_file(tmp_path, ICE), item)
    assert message.startswith(f"--set {item}: key {key}: "), message


def test_set_reaches_into_a_list_of_lists(tmp_path):
    path = scenario_file(tmp_path, ICE)
    s = load_scenario(path, ["route.line[1][0]=-1000.0", "surface.regions[0].center[0][1]=171.5"])
    assert s.route.line[1] == (-1000.0, 157.2)
    assert s.surface.regions[0].center == (-1100.0, 171.5)


@pytest.mark.parametrize("item, words", [
    ("controller.q_diag[6]=1", "controller.q_diag has 6 items (indices 0 to 5)"),
    ("route.line[2][0]=1", "route.line has 2 items (indices 0 to 1)"),
    ("route.line[0][5]=1", "route.line[0] has 2 items (indices 0 to 1)"),
    ("route.line[0][0][0]=1", "route.line[0][0] is a number in"),
    ("obstacles[0].x=1", "no obstacles"),
])
def test_an_index_that_is_not_there_says_what_is(tmp_path, capsys, item, words):
    text = LINE + "[controller]\nq_diag = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n"
    message = check_error(capsys, scenario_file(tmp_path, text), item)
    assert message.startswith(f"--set {item}: ") and words in message, message


# -- regions that would not apply ----------------------------------------------------------------------

@pytest.mark.parametrize("region, key", [
    ('center_latlon = [[95.0, -86.93]]\nradius_m = 20.0', "surface.regions[0].center_latlon[0][0]"),
    ('center_latlon = [[40.41, 190.0]]\nradius_m = 20.0', "surface.regions[0].center_latlon[0][1]"),
    ('polygon_latlon = [[40.41, -86.93], [91.0, -86.93], [40.42, -86.94]]', "surface.regions[0].polygon_latlon[1][0]"),
])
def test_a_region_latitude_or_longitude_out_of_range_is_refused(tmp_path, capsys, region, key):
    text = JSBSIM + f'[[surface.regions]]\ncondition = "icy"\n{region}\n'
    message = check_error(capsys, scenario_file(tmp_path, text))
    assert f"key {key}: " in message, message


@pytest.mark.parametrize("region, key", [
    ("center = [[99999.0, 0.0]]\nradius_m = 20.0", "center[0][0]"),
    ("polygon = [[0.0, 0.0], [30100.0, 0.0], [30100.0, 100.0]]", "polygon[1][0]"),
])
def test_a_region_in_local_metres_far_from_the_airport_is_out_of_range(tmp_path, capsys, region, key):
    text = JSBSIM + f'[[surface.regions]]\ncondition = "icy"\n{region}\n'
    message = check_error(capsys, scenario_file(tmp_path, text))
    assert f"key surface.regions[0].{key}: " in message and "expected a number from -20000 to 20000" in message, message


@pytest.mark.parametrize("region, key", [
    ("center_latlon = [[0.0, 0.0]]\nradius_m = 20.0", "center_latlon[0]"),
    ("polygon_latlon = [[40.41, -86.93], [40.42, -86.93], [41.42, -86.94]]", "polygon_latlon[2]"),
])
def test_a_region_in_lat_lon_far_from_the_airport_is_refused_not_ignored(tmp_path, capsys, region, key):
    text = JSBSIM + f'[[surface.regions]]\ncondition = "icy"\n{region}\n'
    message = check_error(capsys, scenario_file(tmp_path, text))
    assert f"key surface.regions[0].{key}: " in message and "km from KLAF" in message, message
    assert "expected a position within 20 km of the airport" in message, message


def test_too_many_regions_or_vertices_are_refused(tmp_path, capsys):
    disc = '[[surface.regions]]\ncondition = "icy"\ncenter = [[0.0, 0.0]]\nradius_m = 1.0\n'
    message = check_error(capsys, scenario_file(tmp_path, JSBSIM + disc * 51))
    assert "key surface.regions: 51 regions are too many; expected at most 50" in message, message
    ring = ", ".join(f"[{i}.0, {(i * i) % 7}.0]" for i in range(201))
    text = JSBSIM + f'[[surface.regions]]\ncondition = "icy"\npolygon = [{ring}]\n'
    message = check_error(capsys, scenario_file(tmp_path, text))
    assert "key surface.regions[0].polygon: 201 vertices are too many; expected at most 200" in message, message


# -- actuation that would not apply ---------------------------------------------------------------------

@pytest.mark.parametrize("text, item, plant", [
    (LINE, "actuation.throttle_rate=2.0", "jsbsim"),
    (LINE, "actuation.brake_rate=2.0", "jsbsim"),
    (LINE, "actuation.steer_rate_deg_s=20.0", "jsbsim"),
    (JSBSIM, "actuation.force_rate=2.0", "unicycle"),
    (JSBSIM, "actuation.torque_rate=2.0", "unicycle"),
])
def test_a_rate_limit_of_the_other_plant_is_refused_not_ignored(tmp_path, capsys, text, item, plant):
    message = check_error(capsys, scenario_file(tmp_path, text), item)
    key = item.split("=")[0]
    assert message.startswith(f"--set {item}: key {key}: ") and f'plant.type = "{plant}"' in message, message


@pytest.mark.parametrize("text, delay, rate", [(LINE, "0.004", 100), (LINE, "0.005", 100), (JSBSIM, "1e-300", 120)])
def test_a_delay_that_rounds_to_no_delay_is_refused(tmp_path, capsys, text, delay, rate):
    message = check_error(capsys, scenario_file(tmp_path, text), f"actuation.delay_s={delay}")
    assert message.startswith(f"--set actuation.delay_s={delay}: key actuation.delay_s: "), message
    assert f"rounds to no delay: the delay line moves in plant steps ({1000 / rate:.3g} ms at {rate} Hz)" in message


def test_a_delay_of_one_plant_step_is_kept(tmp_path):
    s = load_scenario(scenario_file(tmp_path, LINE), ["actuation.delay_s=0.006"])
    assert s.actuation.delay_s == 0.006


# -- errors found at build time name the --set flag that caused them --------------------------------------

@pytest.mark.parametrize("text, items, key", [
    (LINE, ['sensors.type="noisy"', "sensors.gnss_rate_hz=500.0"], "sensors.gnss_rate_hz"),
    (LINE, ['surface.condition="wet"'], "surface.condition"),
    (LINE, ["surface.friction_factor=0.5"], "surface.friction_factor"),
    (LINE, ["surface.rolling_factor=2.0"], "surface.rolling_factor"),
    (LINE, ["loading.payload_kg=80.0"], "loading.payload_kg"),
    (LINE, ["loading.fuel_fraction=0.5"], "loading.fuel_fraction"),
    (LINE, ['disturbance.wind_model="jsbsim"'], "disturbance.wind_model"),
    (JSBSIM, ["disturbance.force=[10.0, 0.0]", 'disturbance.wind_model="jsbsim"'], "disturbance.force"),
])
def test_build_errors_name_the_set_flag(tmp_path, capsys, text, items, key):
    message = check_error(capsys, scenario_file(tmp_path, text), *items)
    flag = next(i for i in items if i.startswith(key))
    assert message.startswith(f"--set {flag}: key {key}: "), message


def test_a_payload_position_without_a_payload_names_the_key_given(tmp_path, capsys):
    message = check_error(capsys, scenario_file(tmp_path, JSBSIM), "loading.payload_right_m=0.5")
    assert message.startswith("--set loading.payload_right_m=0.5: key loading.payload_right_m: "), message


def test_an_obstacle_speed_just_over_the_bound_says_by_how_much(tmp_path, capsys):
    text = LINE + "[[obstacles]]\nxy = [-1063.7, 164.1]\nvelocity = [-98.5, 17.3]\n"
    message = check_error(capsys, scenario_file(tmp_path, text))
    assert "is 100.0077 m/s; expected at most 100 m/s" in message, message
