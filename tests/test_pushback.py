"""The pushback phase: the timeline and p_ref(t) the monitor judges, the towing law, and whole runs on
the unicycle plant from a stand parked facing away from its only exit (tests/fixtures)."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from taxitest.experiment import run_scenario
from taxitest.plants.tug import SPEED_LIMIT, TowingLaw
from taxitest.pushback import PUSHBACK_SPEED, HandoverController, PhasedReference, Pushback, ShiftedReference
from taxitest.recorder import read_log
from taxitest.reference import build_reference
from taxitest.scenario import load_scenario
from taxitest.scenario.build import build_parts

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "pushback_apron.geojson"


def scenario_file(tmp_path, aircraft="unicycle", plant="unicycle", extra="", top=""):
    rate = 100.0 if plant == "unicycle" else 120.0
    path = tmp_path / "pushback.toml"
    path.write_text(
        f'name = "pushback_{aircraft}_{plant}"\nairport = "{FIXTURE}"\naircraft = "{aircraft}"\n{top}'
        '[route]\nfrom = "Gate 1"\nto = "Gate 2"\nspeed = 3.0\n'
        '[controller]\ntype = "mpc_cbf"\nrate_hz = 10.0\nw = 8.0\nhorizon = 20\n'
        f'[plant]\ntype = "{plant}"\nrate_hz = {rate}\n' + extra
    )
    return path


def _straight_pushback(hold_s=4.0):
    path = build_reference(np.array([[0.0, 0.0], [0.0, 30.0]]), 5.0, 1.0, accel=0.1, decel=0.1, start_speed=0.0,
                           stop_at_end=True)
    taxi = build_reference(np.array([[0.0, 30.0], [100.0, 30.0]]), 5.0, 3.0)
    return Pushback(path, hold_s, -math.pi / 2, 0.0), taxi


def test_p_ref_follows_the_tug_then_holds_then_the_taxi_reference():
    pushback, taxi = _straight_pushback()
    ref = PhasedReference(pushback, taxi)
    t_tow = pushback.t_tow
    assert t_tow == pytest.approx(30.0 / 1.0 + 1.0 / 0.1)  # cruise 20 m + 2 × 5 m ramps at 0.1 m/s²
    assert pushback.t_taxi == pytest.approx(t_tow + 4.0)
    s0 = ref.sample(0.0)
    np.testing.assert_allclose(s0.p, [0.0, 0.0])
    assert float(s0.theta) == pytest.approx(-math.pi / 2)  # the aircraft's heading: moving north, facing south
    mid = ref.sample(t_tow / 2)
    np.testing.assert_allclose(mid.p, [0.0, 15.0], atol=1e-9)
    np.testing.assert_allclose(mid.velocity, [0.0, 1.0], atol=1e-9)  # backwards along the nose
    held = ref.sample(np.array([t_tow + 0.5, pushback.t_taxi - 0.1]))
    np.testing.assert_allclose(held.p, [[0.0, 30.0], [0.0, 30.0]])
    np.testing.assert_allclose(held.velocity, 0.0)
    after = ref.sample(pushback.t_taxi + 10.0)
    np.testing.assert_allclose(after.p, taxi.sample(10.0).p)
    assert ref.duration == pytest.approx(pushback.t_taxi + taxi.duration)
    phases = [pushback.phase(t) for t in (0.0, t_tow - 1e-6, t_tow, pushback.t_taxi)]
    assert phases == ["pushback", "pushback", "hold", "taxi"]
    assert ref.project_at(5.0, np.array([2.0, 10.0])) == pytest.approx((10.0, -2.0))  # right of the tug's path
    assert ref.project_at(pushback.t_taxi + 1.0, np.array([50.0, 32.0])) == pytest.approx((30.0 + 50.0, 2.0))
    shifted = ShiftedReference(taxi, pushback.t_taxi)
    np.testing.assert_allclose(shifted.sample(pushback.t_taxi + 3.0).p, taxi.sample(3.0).p)


def test_the_controller_waits_for_the_handover():
    pushback, _ = _straight_pushback()

    class Inner:
        dt = 0.1
        calls = []

        def make_step(self, t, x):
            self.calls.append(t)
            return np.array([1.0, 2.0]), None

    inner = Inner()
    handover = HandoverController(inner, pushback)
    u, info = handover.make_step(1.0, np.zeros(6))
    assert np.all(u == 0.0) and info.status == "pushback" and math.isnan(info.solve_ms)
    assert handover.make_step(pushback.t_tow + 0.1, np.zeros(6))[1].status == "hold"
    assert inner.calls == []
    assert np.all(handover.make_step(pushback.t_taxi, np.zeros(6))[0] == [1.0, 2.0])


def test_towing_law_pushes_back_along_the_path_and_corrects_heading_and_offset():
    pushback, _ = _straight_pushback()
    path = pushback.path
    law = TowingLaw()
    t = 20.0  # cruising north at 1 m/s; the aircraft faces south
    on = path.sample(t)
    x = np.array([on.p[0], on.p[1], 0.0, 1.0, -math.pi / 2, 0.0])
    cmd = law.command(t, x, path, 0.01)
    assert cmd.yaw_rate == pytest.approx(0.0, abs=1e-12) and cmd.reverse_speed == pytest.approx(1.0)
    assert abs(cmd.accel) < 1e-9
    right = x.copy()
    right[0] += 1.0  # 1 m east = right of the northbound motion: steer the motion left (counter-clockwise)
    assert law.command(t, right, path, 0.01).yaw_rate == pytest.approx(0.09 * 1.0 * 1.0)
    turned = x.copy()
    turned[4] += 0.1  # nose 0.1 rad left of south: the motion points 0.1 rad left of north
    assert law.command(t, turned, path, 0.01).yaw_rate == pytest.approx(-0.6 * 0.1)
    behind = x.copy()
    behind[1] -= 10.0  # 10 m behind p_ref(t): hurry, but never above the tug's limit
    assert law.command(t, behind, path, 0.01).reverse_speed == SPEED_LIMIT
    assert law.command(t, behind, path, 0.01).accel < 0.0  # more push backwards


def test_unicycle_is_pushed_back_then_taxis_to_the_stand_nose_in(tmp_path):
    result = run_scenario(load_scenario(scenario_file(tmp_path)), tmp_path / "out", progress=False, plots=False)
    m = result.metrics
    assert m["reached_goal"] and m["min_h_ref"] >= 0.0 and m["time_in_violation_s"] == 0.0
    log = read_log(tmp_path / "out" / "log.csv")
    phase = np.array(log["phase"])
    assert phase[0] == "pushback" and phase[-1] == "taxi"
    assert list(dict.fromkeys(phase)) == ["pushback", "taxi"]  # the unicycle has no engines to spool: no hold
    assert log["theta"][0] == pytest.approx(-math.pi / 2)  # the stand's parked heading (180° true)
    towed = phase == "pushback"
    theta = np.array(log["theta"])
    along = np.array(log["vx"]) * np.cos(theta) + np.array(log["vy"]) * np.sin(theta)
    assert along[towed].max() <= 1e-6  # tail first all the way
    assert -along[towed].min() <= SPEED_LIMIT + 0.05
    assert np.max(np.array(log["tracking_error"])[towed]) < 1.0
    assert set(np.array(log["status"])[towed]) == {"pushback"}
    assert np.all(np.array(log["u_F"])[towed] == 0.0)
    first_taxi = int(np.argmax(~towed))
    assert theta[first_taxi] == pytest.approx(0.0, abs=0.05)  # left facing east along taxiway A
    # the unicycle's pushback radius is its q = 5 m: left 5·tan(45°) + 5 m west of A/G1
    np.testing.assert_allclose([log["x"][first_taxi], log["y"][first_taxi]], [-10.0, 50.0], atol=0.5)
    with open(tmp_path / "out" / "columns.csv", newline="") as fh:
        units = {row["column"]: row["unit"] for row in csv.DictReader(fh)}
    assert list(units) == list(log) and units["phase"] == "-" and units["u_F"] == "N"


def test_safety_is_judged_during_the_pushback(tmp_path):
    # An obstacle on the tug's path: the controller is idle while towed, so nothing avoids it and the
    # verdict must say so (it is judged against Δ on every plant step of the pushback too).
    extra = '[[obstacles]]\nname = "tug in the way"\nxy = [0.0, 30.0]\nsafe_distance = 10.0\n'
    result = run_scenario(load_scenario(scenario_file(tmp_path, extra=extra)), tmp_path / "out", progress=False,
                          plots=False)
    m = result.metrics
    assert m["min_h_obs"] < 0.0 and not result.ok
    log = read_log(tmp_path / "out" / "log.csv")
    bad = np.array(log["h_obs_min_hold"]) < 0
    assert set(np.array(log["phase"])[bad]) == {"pushback"}


def test_a_tug_that_does_not_move_is_a_corridor_violation(tmp_path, monkeypatch):
    from taxitest.plants import tug

    monkeypatch.setattr(tug, "TowingLaw", lambda: TowingLaw(speed_limit=0.0))  # a tug that never pushes
    result = run_scenario(load_scenario(scenario_file(tmp_path, top="duration = 40.0\n")), tmp_path / "out",
                          progress=False, plots=False)
    assert result.metrics["min_h_ref"] < 0.0 and result.metrics["time_in_violation_s"] > 1.0


def test_the_start_pose_is_the_stands_parked_heading(tmp_path):
    parts = build_parts(load_scenario(scenario_file(tmp_path)))
    assert (parts.start.x, parts.start.y) == pytest.approx((0.0, 0.0), abs=1e-3)
    assert parts.start.theta == pytest.approx(-math.pi / 2)
    assert parts.pushback is not None and parts.pushback.hold_s == 0.0
    assert parts.reference.sample(0.0).theta == pytest.approx(-math.pi / 2)
    assert PUSHBACK_SPEED == pytest.approx(float(np.max(parts.pushback.path.sample(np.linspace(0, 60, 601)).speed)))


@pytest.mark.parametrize("value", ["nan", "inf", "1e9", "-3.0", '"wide"'])
def test_a_bad_pushback_radius_names_the_descriptor_key(tmp_path, value):
    from taxitest.aircraft import load_aircraft, resolve_path
    from taxitest.errors import InputError

    text = resolve_path("737").read_text()
    bad = tmp_path / "bad737.toml"
    bad.write_text(text.replace("pushback_radius_m = 19.0", f"pushback_radius_m = {value}", 1))
    with pytest.raises(InputError, match=r"bad737.toml: key routing.pushback_radius_m: "):
        load_aircraft(str(bad))
