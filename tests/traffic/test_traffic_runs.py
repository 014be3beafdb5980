"""Whole traffic runs from the shipped scenarios, judged from what they wrote.

The separation of each pair is recomputed here from the logs (log.csv and traffic/<name>.csv: the plant states
at every control step) and from separation.csv (the least distance over every plant step), and checked
against the pair's safe distance recomputed from the aircraft descriptors.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.experiment import run_scenario
from taxitest.mavlink import link
from taxitest.recorder import read_log
from taxitest.scenario import load_scenario
from taxitest.traffic.results import read_separation

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios" / "traffic"
CLEARANCE = 3.0  # [m] the default [coordination] clearance_m
UNICYCLE = ['plant.type="unicycle"', "plant.rate_hz=100.0"]


def radius(name: str) -> float:
    a = load_aircraft(name)
    return 0.5 * math.hypot(a.wingspan_m, a.length_m)


def run(name: str, tmp_path: Path, overrides=()):
    scenario = load_scenario(SCENARIOS / f"{name}.toml", list(overrides))
    return run_scenario(scenario, tmp_path / name, progress=False, plots=False)


def positions(log: dict):
    return np.asarray(log["t"]), np.column_stack([log["x"], log["y"]])


def logged_separation(out: Path, a: str, b: str) -> float:
    """The least distance between a and b at every logged control step of either (the other interpolated;
    before its first row an aircraft stands where its log begins)."""
    logs = {n: read_log(out / "log.csv" if n == "ego" else out / "traffic" / f"{n}.csv") for n in (a, b)}
    (ta, pa), (tb, pb) = positions(logs[a]), positions(logs[b])
    t = np.union1d(ta, tb)
    qa = np.column_stack([np.interp(t, ta, pa[:, 0]), np.interp(t, ta, pa[:, 1])])
    qb = np.column_stack([np.interp(t, tb, pb[:, 0]), np.interp(t, tb, pb[:, 1])])
    return float(np.min(np.hypot(*(qa - qb).T)))


def plant_separation(out: Path, pair: str) -> float:
    """The least distance over every plant step, from separation.csv."""
    return float(np.nanmin(read_separation(out / "separation.csv")[pair]))


def check_separation(result, a: str, b: str, delta: float):
    pair = "~".join(sorted((a, b)))
    from_logs = logged_separation(result.out_dir, a, b)
    on_plant_steps = plant_separation(result.out_dir, pair)
    assert on_plant_steps > delta and from_logs > delta
    assert on_plant_steps <= from_logs * (1 + 1e-8)  # every control step is a plant step
    assert result.metrics["separation"][pair]["safe_distance_m"] == pytest.approx(delta, abs=1e-9)
    assert result.metrics["separation"][pair]["min_distance_m"] == pytest.approx(on_plant_steps, abs=1e-4)
    return on_plant_steps


@pytest.mark.slow
@pytest.mark.jsbsim
def test_the_crossing_on_jsbsim_reaches_both_goals_and_keeps_separation(tmp_path):
    result = run("klaf_crossing", tmp_path)
    m = result.metrics
    assert m["reached_goal"] and m["ego"]["status"] == "reached_goal" and m["traffic"]["b"]["status"] == "reached_goal"
    delta = 2 * radius("c172p") + CLEARANCE
    check_separation(result, "ego", "b", delta)
    assert m["safe"] and result.ok
    (hold,) = m["resolution"]["holds"]
    assert hold["aircraft"] == "b" and hold["node"] == "HS 10/28 B4#49" and hold["duration_s"] > 0
    # the hold is in b's log: it stood still at the hold-short point, then went on
    b = read_log(result.out_dir / "traffic" / "b.csv")
    t, speed = np.asarray(b["t"]), np.asarray(b["speed"])
    during = (t > hold["t_stop_s"] + 1.0) & (t < hold["t_stop_s"] + hold["duration_s"] - 1.0)
    assert during.any() and speed[during].max() < 0.5
    assert speed[t > hold["t_stop_s"] + hold["duration_s"] + 10.0].max() > 2.0


@pytest.mark.slow
@pytest.mark.jsbsim
def test_without_resolution_the_barriers_keep_separation_or_the_deadlock_is_reported(tmp_path):
    result = run("klaf_crossing_no_resolution", tmp_path)
    m = result.metrics
    assert m["resolution"]["holds"] == [] and m["resolution"]["unresolved"]  # the conflict was left to them
    assert m["status"] in ("reached_goal", "deadlock")
    if m["status"] == "deadlock":
        assert set(m["deadlock"]["members"]) == {"ego", "b"}
    check_separation(result, "ego", "b", 2 * radius("c172p") + CLEARANCE)
    assert m["separation_safe"]


@pytest.mark.slow
@pytest.mark.jsbsim
def test_head_on_on_one_taxiway_ends_as_a_deadlock_not_a_timeout(tmp_path):
    result = run("klaf_head_on", tmp_path)
    m = result.metrics
    assert m["status"] == "deadlock" and not result.ok
    assert set(m["deadlock"]["members"]) == {"ego", "b"} and "waits for" in m["deadlock"]["reason"]
    limit = tomllib.loads((result.out_dir / "scenario.toml").read_text())["duration"]
    assert m["stopped_at_s"] < limit - 30.0  # found, not timed out
    check_separation(result, "ego", "b", 2 * radius("c172p") + CLEARANCE)
    assert "deadlock" in result.verdict()


@pytest.mark.slow
@pytest.mark.jsbsim
def test_the_ego_gives_way_to_a_tug_crossing_in_front(tmp_path):
    result = run("klaf_tug", tmp_path)
    m = result.metrics
    assert m["reached_goal"] and m["safe"]
    (hold,) = m["resolution"]["holds"]
    assert hold["aircraft"] == "ego" and hold["gives_way_to"] == "tug"
    tug = read_log(result.out_dir / "traffic" / "tug.csv")
    assert tug["status"][0] == "scripted" and max(tug["speed"]) == pytest.approx(3.0, abs=0.01)
    check_separation(result, "ego", "tug", radius("c172p") + 0.5 * math.hypot(6.0, 2.5) + CLEARANCE)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_c172p_follows_a_737_on_one_taxiway(tmp_path):
    result = run("klaf_follow", tmp_path)
    m = result.metrics
    assert m["reached_goal"] and m["safe"], result.verdict()
    assert [h["aircraft"] for h in m["resolution"]["holds"]] == ["ego"]
    check_separation(result, "ego", "b737", radius("c172p") + radius("737") + CLEARANCE)
    assert m["traffic"]["b737"]["aircraft"] == "737"
    other = m["provenance"]["traffic"]["b737"]  # the other aircraft's descriptor and adapter are recorded too
    assert other["aircraft"]["file"].endswith("737.toml") and other["jsbsim_model_file"]["file"].endswith("737.xml")
    assert m["provenance"]["aircraft"]["file"].endswith("c172p.toml")


@pytest.mark.slow
def test_four_aircraft_at_heathrow(tmp_path):
    result = run("egll_four", tmp_path)
    m = result.metrics
    assert m["reached_goal"] and m["safe"], result.verdict()
    assert set(m["traffic"]) == {"b", "c", "d"} and len(m["separation"]) == 6
    assert m["resolution"]["holds"] and not m["resolution"]["unresolved"]
    sizes = {"ego": radius("737"), "b": radius("737"), "c": radius("737"), "d": radius("c172p")}
    for pair in m["separation"]:
        a, b = pair.split("~")
        check_separation(result, a, b, sizes[a] + sizes[b] + CLEARANCE)


def cli(*args, timeout=600, **kwargs):
    return subprocess.run([sys.executable, "-m", "taxitest", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=kwargs.pop("cwd", ROOT), **kwargs)


@pytest.mark.slow
def test_run_exits_1_when_another_aircraft_breaks_its_corridor(tmp_path):
    """Without resolution on the controllers' own model, b waits for the ego and falls out of its corridor while
    the ego stays safe: the run still fails."""
    sets = [x for s in UNICYCLE + ["coordination.resolution=false"] for x in ("--set", s)]
    done = cli("run", str(SCENARIOS / "klaf_crossing.toml"), "--out", str(tmp_path / "r"), "--quiet",
               "--no-plots", *sets)
    assert done.returncode == 1, done.stdout + done.stderr
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["ego"]["safe"] and not m["traffic"]["b"]["safe"] and not m["safe"]
    assert "b: min h_ref" in done.stdout and m["separation_safe"]


def test_a_short_traffic_run_streams_two_systems_and_adsb_to_a_tlog(tmp_path):
    tlog = tmp_path / "run.tlog"
    sets = [x for s in UNICYCLE + ["duration=12.0", "traffic[0].start_time=0.0", "coordination.resolution=false"]
            for x in ("--set", s)]
    done = cli("run", str(SCENARIOS / "klaf_crossing.toml"), "--out", str(tmp_path / "r"), "--quiet", "--no-plots",
               "--tlog", str(tlog), "--mavlink-sysid", "5", *sets)
    assert done.returncode == 1, done.stderr  # a timeout: 12 s is not enough to reach the goals
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["status"] == "timeout"
    log = link.mavutil().mavlink_connection(str(tlog))
    seen = {}
    while (msg := log.recv_match()) is not None:
        seen.setdefault(msg.get_type(), set()).add(msg.get_srcSystem())
    assert seen["GLOBAL_POSITION_INT"] == {5, 6} and seen["HEARTBEAT"] == {5, 6}
    assert seen["ADSB_VEHICLE"] == {5}


def test_bad_traffic_is_exit_2_and_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIOS / "klaf_crossing.toml").read_text().replace('from = "RWY 10/28 B4"', 'from = "C/C1/F"'))
    done = cli("run", str(bad), "--out", str(tmp_path / "r"), "--check")
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "ego and b start 0.0 m apart, inside their safe distance 16.7 m" in done.stderr
    bad.write_text((SCENARIOS / "klaf_crossing.toml").read_text().replace('to = "B/D"', 'to = "Nowhere"'))
    done = cli("run", str(bad), "--check")
    assert done.returncode == 2 and "traffic[0]" in done.stderr and "'Nowhere'" in done.stderr
    done = cli("run", str(SCENARIOS / "klaf_crossing.toml"), "--check", "--set", "traffic[0].start_time=nan")
    assert done.returncode == 2 and "traffic[0].start_time" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.slow
def test_an_interrupted_traffic_run_keeps_its_logs_and_says_so(tmp_path):
    out = tmp_path / "r"
    sets = [x for s in UNICYCLE for x in ("--set", s)]
    proc = subprocess.Popen([sys.executable, "-m", "taxitest", "run", str(SCENARIOS / "klaf_crossing.toml"), "--out",
                             str(out), "--quiet", "--no-plots", *sets], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    deadline = time.monotonic() + 120.0
    while not (out / "traffic" / "b.csv").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)  # b starts at t = 49 s of simulated time: let it log a little
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 1
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "interrupted" and not m["reached_goal"]
    assert read_log(out / "log.csv")["t"] and (out / "separation.csv").exists()


def stand_scenario(tmp_path: Path, start_time: float) -> Path:
    path = tmp_path / "stand.toml"
    text = (SCENARIOS / "klaf_crossing.toml").read_text()
    text = text.replace('from = "RWY 10/28 B4"', 'from = "Main_Term"').replace("start_time = 49.0",
                                                                                f"start_time = {start_time}")
    path.write_text(text.replace('type = "jsbsim"', 'type = "unicycle"').replace("rate_hz = 120.0", "rate_hz = 100.0"))
    return path


def test_another_aircraft_may_start_from_a_stand_with_a_pushback(tmp_path):
    """Its track for the conflict check follows the tug's path until the tow ends, then its re-timed taxi
    reference; its safety monitor judges the pushback like the ego's; its controller tracks the taxi part."""
    from taxitest.scenario.build import build_parts
    from taxitest.traffic.build import PushbackTrack, build_traffic

    scenario = load_scenario(stand_scenario(tmp_path, 0.0))
    tp = build_traffic(scenario, scenario.traffic, build_parts(scenario), build_parts)
    b = tp.member("b")
    assert isinstance(b.track, PushbackTrack) and b.parts.pushback is not None
    push = b.parts.pushback
    t = np.linspace(0.0, push.t_tow - 0.1, 20)
    np.testing.assert_allclose(b.track.position(t), push.path.sample(t).p)
    np.testing.assert_allclose(b.reference.sample(t).p, push.path.sample(t).p)  # what the monitor judges
    after = np.linspace(push.t_taxi, push.t_taxi + 30.0, 5)
    np.testing.assert_allclose(b.parts.control_reference.sample(after).p, b.track.position(after))


def test_a_pushback_start_with_a_start_time_is_refused(tmp_path):
    done = cli("run", str(stand_scenario(tmp_path, 20.0)), "--check")
    assert done.returncode == 2 and "traffic[0]" in done.stderr and "pushback" in done.stderr
    assert done.stderr.count("\n") == 1


def test_vehicles_on_airport_nodes_and_on_apt_dat_service_roads(tmp_path):
    """A vehicle's path from airport nodes, and one from an apt.dat's 1201/1206 rows (a hand-made network
    placed on KLAF), both as a scenario builds them."""
    from taxitest.airport import load_airport
    from taxitest.scenario.build import build_parts
    from taxitest.traffic.build import build_traffic

    klaf = load_airport("KLAF")
    lat = [round(klaf.nodes[klaf.find_node(n).id].lat, 7) for n in ("C/C1/F", "C#64")]
    lon = [round(klaf.nodes[klaf.find_node(n).id].lon, 7) for n in ("C/C1/F", "C#64")]
    apt = tmp_path / "roads.apt.dat"
    apt.write_text("I\n1100 test\n1 606 0 0 KLAF Purdue\n"
                   f"1201 {lat[0] + 0.0005:.7f} {lon[0]:.7f} both 1 north_of_C\n"
                   f"1201 {lat[0] - 0.0005:.7f} {lon[0]:.7f} both 2 south_of_C\n"
                   f"1201 {lat[1] - 0.0005:.7f} {lon[1]:.7f} both 3\n"
                   "1206 1 2 twoway\n1206 2 3 oneway\n99\n")
    text = (SCENARIOS / "klaf_tug.toml").read_text().replace('type = "jsbsim"', 'type = "unicycle"').replace(
        "rate_hz = 120.0", "rate_hz = 100.0")
    text += ('\n[[vehicles]]\nname = "truck"\nservice_roads = "roads.apt.dat"\nfrom = "north_of_C"\nto = "3"\n'
             'start_time = 200.0\n\n[[vehicles]]\nname = "cart"\nnodes = ["B/B3/C", "B#48"]\nstart_time = 300.0\n')
    path = tmp_path / "s.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    tp = build_traffic(scenario, scenario.traffic, build_parts(scenario), build_parts)
    truck, cart = tp.vehicles["truck"], tp.vehicles["cart"]
    start, end = klaf.frame.to_local_point(lat[0] + 0.0005, lon[0]), klaf.frame.to_local_point(lat[1] - 0.0005, lon[1])
    np.testing.assert_allclose(truck.position(0.0), start, atol=1e-6)
    np.testing.assert_allclose(truck.position(truck.duration + 1.0), end, atol=1e-6)
    np.testing.assert_allclose(cart.position(cart.duration + 1.0), klaf.xy(klaf.find_node("B#48").id), atol=1e-6)
    assert tp.safe[("cart", "ego")] == pytest.approx(radius("c172p") + 0.5 * math.hypot(6.0, 2.5) + CLEARANCE)


@pytest.mark.parametrize("command, link", [("serve", "udpin:127.0.0.1:14998"),
                                           ("hil-client", "udpout:127.0.0.1:14998")])
def test_one_aircraft_commands_refuse_traffic_scenarios(command, link):
    done = cli(command, str(SCENARIOS / "klaf_crossing.toml"), "--link", link)
    assert done.returncode == 2 and f"`taxitest {command}` drives one aircraft" in done.stderr


def test_a_traffic_runs_robustness_is_its_least_margin_of_any_aircraft_or_pair():
    from taxitest.traffic.experiment import _robustness

    sep = {"min_separation_margin_m": 1.5}
    assert _robustness({"robustness_m": 4.0}, {"b": {"robustness_m": 2.0}}, sep) == 1.5
    assert _robustness({"robustness_m": 4.0}, {"b": {"robustness_m": -0.5}}, sep) == -0.5
    assert _robustness({"robustness_m": 4.0}, {}, {"min_separation_margin_m": None}) == -math.inf
    assert _robustness({"robustness_m": None}, {}, sep) is None


TINY = """name = "tiny_traffic"
airport = "KLAF"
aircraft = "unicycle"
[route]
line = [[-1122.8, 174.5], [-1063.7, 164.1]]
speed = 3.0
stop_at_end = true
decel = 0.3
[model]
force_min = -3.0
force_max = 3.0
[controller]
type = "pid_cbf"
rate_hz = 10.0
w = 8.0
[plant]
type = "unicycle"
rate_hz = 100.0
[[traffic]]
name = "b"
line = [[-1122.8, 274.5], [-1063.7, 264.1]]
"""  # two unicycles on parallel 60 m lines 100 m apart (about 21 s each, a second of wall time)


def tiny(tmp_path: Path, text: str = TINY) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(text)
    return path


def test_an_aircraft_that_would_start_after_the_runs_end_is_refused(tmp_path):
    """With duration = 30 s the ego is done at 21 s; b, set to start at 100 s, used to run on to 121 s past the
    limit and reach its goal (exit 0), or run for ever if it never got there."""
    done = cli("run", str(tiny(tmp_path)), "--out", str(tmp_path / "r"), "--quiet", "--no-plots",
               "--set", "duration=30.0", "--set", "traffic[0].start_time=100.0")
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "traffic[0].start_time" in done.stderr and "duration" in done.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


@pytest.mark.parametrize("capacity_kib", [48, 64, 100])
def test_a_full_disk_keeps_a_traffic_runs_logs_and_its_metrics(tmp_path, monkeypatch, capsys, capacity_kib):
    """The disk fills while the logs are written: the run is an io_error with metrics.json written (the
    results folder's reserve is given back for it, as for one aircraft), not a run without a verdict."""
    from full_disk import FullDisk

    from taxitest.cli import main

    out = tmp_path / "out"
    out.mkdir()
    scenario = tiny(tmp_path)
    FullDisk(out, capacity_kib * 1024, monkeypatch)
    code = main(["run", str(scenario), "--out", str(out), "--quiet", "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "No space left on device" in err[0], err
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "io_error" and m["safe"] is False and not m["reached_goal"]
    assert 0 < len(read_log(out / "log.csv")["t"])


def test_a_full_disk_before_a_traffic_run_names_the_file(tmp_path, monkeypatch, capsys):
    from full_disk import FullDisk

    from taxitest.cli import main

    out = tmp_path / "out"
    out.mkdir()
    scenario = tiny(tmp_path)
    FullDisk(out, 24 * 1024, monkeypatch)
    code = main(["run", str(scenario), "--out", str(out), "--quiet", "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "No space left on device" in err[0] and ".csv" in err[0], err


def test_a_pair_whose_safe_distance_comes_out_zero_is_refused(tmp_path):
    """Two unicycles (no size) with clearance_m = 0 had Δ = 0: head-on through each other (least separation
    1e-12 m) was judged safe, exit 0. A Δ that is not positive is refused as separation_m = 0 is."""
    head_on = TINY.replace("line = [[-1122.8, 274.5], [-1063.7, 264.1]]", "line = [[-1063.7, 164.1], [-1122.8, 174.5]]")
    head_on += "[coordination]\nresolution = false\nclearance_m = 0.0\n"
    done = cli("run", str(tiny(tmp_path, head_on)), "--check")
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "pair b~ego" in done.stderr and "clearance_m" in done.stderr


def test_separation_csv_that_cannot_be_completed_makes_the_run_an_io_error(tmp_path, monkeypatch):
    """The last windows of separation.csv are written after the loop; an OSError there was swallowed and the
    run passed (reached_goal, exit 0) with a separation log cut short."""
    import errno

    from taxitest.traffic import results, separation

    closed = []
    real_close, real_write = separation.SeparationMonitor.close, results.SeparationWriter.write

    def close(self, until):
        closed.append(until)
        return real_close(self, until)

    def write(self, windows):
        if closed:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        return real_write(self, windows)

    monkeypatch.setattr(separation.SeparationMonitor, "close", close)
    monkeypatch.setattr(results.SeparationWriter, "write", write)
    result = run_scenario(load_scenario(tiny(tmp_path)), tmp_path / "r", progress=False, plots=False)
    assert closed and result.outcome.status == "io_error" and not result.ok
    assert "separation.csv" in result.outcome.reason and result.metrics["safe"] is False


def test_the_run_says_where_the_traffic_results_are(tmp_path):
    done = cli("run", str(tiny(tmp_path)), "--out", str(tmp_path / "r"), "--quiet", "--no-plots")
    assert done.returncode == 0, done.stdout + done.stderr
    listed = next(line for line in done.stdout.splitlines() if "results in" in line)
    assert "separation.csv" in listed and "traffic/b.csv" in listed, listed


def test_an_aircraft_that_had_not_started_when_the_run_stopped_says_when_the_run_stopped(tmp_path, monkeypatch):
    """Ctrl-C at t = 5 s while b waits for its start at 14 s: b's metrics said it stopped at 14 s, a time the
    run never reached."""
    from taxitest.runner import Stack

    real = Stack.advance

    def advance(self):
        if self.t >= 5.0:
            raise KeyboardInterrupt("interrupted by the user")
        return real(self)

    monkeypatch.setattr(Stack, "advance", advance)
    scenario = load_scenario(tiny(tmp_path), ["traffic[0].start_time=14.0"])
    result = run_scenario(scenario, tmp_path / "r", progress=False, plots=False)
    b = result.metrics["traffic"]["b"]
    assert result.outcome.status == "interrupted" and b["status"] == "interrupted"
    assert b["stopped_at_s"] == pytest.approx(result.outcome.stopped_at) and b["stopped_at_s"] < 5.1


def test_a_vehicle_placed_by_latlon_far_from_the_airport_is_refused(tmp_path):
    """[lon, lat] for [lat, lon] puts the tug in Antarctica: the run went ahead (its limit 22 h) with a
    vehicle that never came near anyone, as an obstacle given by latlon that far is refused."""
    swapped = TINY + '[[vehicles]]\nname = "tug"\nlatlon = [[-86.9366, 40.4133], [-86.9366, 40.4120]]\n'
    done = cli("run", str(tiny(tmp_path, swapped)), "--check")
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count("\n") == 1 and "vehicles[0].latlon[0]" in done.stderr and "km from KLAF" in done.stderr
