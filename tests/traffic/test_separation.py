"""Separation on plant states: known least distances, plants at different rates, vehicles, non-finite values."""

import math

import numpy as np
import pytest

from taxitest.traffic.separation import SeparationMonitor
from taxitest.traffic.sizes import aircraft_radius, pair_key, pair_safe_distance, vehicle_radius
from taxitest.traffic.vehicles import GroundVehicle, VehicleSpec


def feed(monitor, name, t, xy):
    for ti, p in zip(t, xy):
        monitor.add(name, ti, p)


def test_two_aircraft_crossing_at_different_plant_rates():
    """a east along y = 0 at 3 m/s, b north along x = 10 at 3 m/s, both at the origin line at t = 10 s: least
    distance 10/√2 at t = 10 + 10/6 s (a at 100 Hz, b at 120 Hz)."""
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 5.0})
    ta, tb = np.arange(0, 2001) / 100.0, np.arange(0, 2401) / 120.0
    feed(mon, "a", ta, np.column_stack([-30 + 3 * ta, 0 * ta]))
    feed(mon, "b", tb, np.column_stack([10 + 0 * tb, -30 + 3 * tb]))
    for until in (3.0, 7.77, 12.0, 20.0):
        mon.flush(until)
    rec = mon.pairs[pair_key("a", "b")]
    assert rec.min_distance == pytest.approx(10 / math.sqrt(2), abs=1e-3)
    assert rec.at == pytest.approx(10 + 10 / 6, abs=0.01)
    assert rec.violation_s == 0.0 and rec.margin > 0


def test_time_closer_than_the_safe_distance_is_a_violation():
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 20.0})
    t = np.arange(0, 2001) / 100.0
    feed(mon, "a", t, np.column_stack([-30 + 3 * t, 0 * t]))
    feed(mon, "b", t, np.column_stack([30 - 3 * t, 0 * t]))  # head-on: d = |60 − 6t| < 20 for t in (6.67, 13.33)
    mon.close(20.0)
    rec = mon.least()
    assert rec.min_distance == pytest.approx(0.0, abs=1e-9)
    assert rec.violation_s == pytest.approx(40 / 6, abs=0.02)
    assert sum(row["a~b"][1] for _, row in mon.windows) == pytest.approx(rec.violation_s)
    assert rec.margin == pytest.approx(-20.0)


def test_an_aircraft_before_its_first_state_stands_where_it_starts_and_after_its_last_where_it_stopped():
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 1.0})
    t = np.arange(0, 1001) / 100.0
    feed(mon, "a", t, np.column_stack([t, 0 * t]))
    feed(mon, "b", [5.0, 6.0], [(50.0, 0.0), (40.0, 0.0)])  # b: parked at 50 until 5 s, then stands at 40
    mon.close(10.0)
    assert mon.least().min_distance == pytest.approx(30.0)


def test_vehicles_are_evaluated_at_the_aircraft_plant_steps():
    tug = GroundVehicle(VehicleSpec("tug", ((0, -50), (0, 50)), speed=5.0))
    mon = SeparationMonitor(["a"], {"tug": tug}, {("a", "tug"): 4.0})
    t = np.arange(0, 3001) / 100.0
    feed(mon, "a", t, np.column_stack([8.0 + 0 * t, 0 * t]))
    mon.close(30.0)
    assert mon.least().min_distance == pytest.approx(8.0, abs=1e-6)


def test_a_non_finite_position_is_a_violation():
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 5.0})
    feed(mon, "a", [0.0, 0.01, 0.02], [(0, 0), (float("nan"), 0), (0, 0)])
    feed(mon, "b", [0.0, 0.01, 0.02], [(100, 0), (100, 0), (100, 0)])
    mon.close(0.02)
    rec = mon.least()
    assert rec.non_finite and rec.margin == -math.inf and rec.violation_s > 0
    assert rec.as_dict()["margin_m"] is None


def test_windows_hold_the_least_distance_of_each_window():
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 1.0}, window_s=1.0)
    t = np.arange(0, 401) / 100.0
    feed(mon, "a", t, np.column_stack([t, 0 * t]))
    feed(mon, "b", t, np.column_stack([0 * t + 10, 0 * t]))
    mon.flush(2.5)
    mon.close(4.0)
    starts = [w for w, _ in mon.windows]
    assert starts == [0.0, 1.0, 2.0, 3.0, 4.0]
    least = [row["a~b"][0] for _, row in mon.windows]
    np.testing.assert_allclose(least, [10 - 0.99, 10 - 1.99, 10 - 2.99, 10 - 3.99, 6.0], atol=1e-9)


def test_safe_distances_from_sizes():
    c172 = aircraft_radius(10.9, 8.2)  # JSBSim c172p wingspan 35.8 ft; C172P length 26 ft 11 in
    b737 = aircraft_radius(28.9, 33.4)  # JSBSim 737 wingspan 94.7 ft; 737-300 length 109 ft 7 in
    assert c172 == pytest.approx(6.82, abs=0.01) and b737 == pytest.approx(22.08, abs=0.01)
    assert pair_safe_distance(c172, b737, 3.0) == pytest.approx(31.9, abs=0.01)
    assert vehicle_radius(6.0, 2.5) == pytest.approx(3.25)
    assert pair_key("tug", "ego") == pair_key("ego", "tug") == "ego~tug"


def test_separation_csv_round_trip_and_metrics_from_it(tmp_path):
    from taxitest.traffic.results import SeparationWriter, read_separation, separation_metrics

    mon = SeparationMonitor(["a", "b", "c"], {}, {("a", "b"): 20.0, ("a", "c"): 5.0, ("b", "c"): 5.0})
    t = np.arange(0, 2001) / 100.0
    feed(mon, "a", t, np.column_stack([-30 + 3 * t, 0 * t]))
    feed(mon, "b", t, np.column_stack([30 - 3 * t, 0 * t]))
    feed(mon, "c", t, np.column_stack([0 * t, 100 + 0 * t]))
    writer = SeparationWriter(tmp_path / "separation.csv", list(mon.pairs))
    for until in (5.0, 12.3, 20.0):
        mon.flush(until)
        writer.write(mon.windows)
    mon.close(20.0)
    writer.write(mon.windows)
    writer.close()
    cols = read_separation(tmp_path / "separation.csv")
    m = separation_metrics(cols, {k: r.safe_distance for k, r in mon.pairs.items()})
    ab = m["separation"]["a~b"]
    assert ab["min_distance_m"] == pytest.approx(mon.pairs["a~b"].min_distance, abs=1e-4)
    assert ab["violation_s"] == pytest.approx(mon.pairs["a~b"].violation_s, rel=1e-4)
    assert m["min_separation_m"] == pytest.approx(0.0, abs=1e-4) and not m["separation_safe"]
    assert m["min_separation_margin_m"] == pytest.approx(-20.0, abs=1e-4)
    assert m["separation"]["a~c"]["min_distance_m"] == pytest.approx(100.0, abs=1e-3)


def test_metrics_call_a_pair_never_evaluated_or_not_finite_unsafe():
    from taxitest.traffic.results import separation_metrics

    m = separation_metrics({"t": [0.0, 0.1], "a~b": [30.0, math.nan], "a~b violation_s": [0.0, 0.01]},
                           {"a~b": 10.0, "a~c": 10.0})
    assert not m["separation_safe"] and m["min_separation_margin_m"] is None
    assert m["separation"]["a~b"]["finite"] is False and m["separation"]["a~c"]["evaluated"] is False


def test_a_pair_of_aircraft_that_both_wait_is_judged_in_every_window():
    mon = SeparationMonitor(["a", "b", "c"], {}, {("a", "b"): 5.0, ("a", "c"): 5.0, ("b", "c"): 5.0}, window_s=1.0)
    mon.add("b", 0.0, (50.0, 0.0))  # b and c stand at their starts; only a moves
    mon.add("c", 0.0, (50.0, 30.0))
    t = np.arange(0, 401) / 100.0
    feed(mon, "a", t, np.column_stack([t, 0 * t]))
    mon.close(4.0)
    assert all("b~c" in row for _, row in mon.windows)
    assert mon.pairs["b~c"].min_distance == pytest.approx(30.0)


def test_a_vehicle_that_passes_between_two_evaluations_is_caught():
    """A fast vehicle crosses the aircraft's position between two plant steps of a slow plant (1 Hz here):
    the closest approach on the straight relative path between them counts."""
    mon = SeparationMonitor(["a", "b"], {}, {("a", "b"): 5.0})
    feed(mon, "a", [0.0, 1.0, 2.0], [(0.0, 0.0)] * 3)
    feed(mon, "b", [0.0, 1.0, 2.0], [(-50.0, 1.0), (50.0, 1.0), (150.0, 1.0)])  # passes 1 m away at t = 0.5 s
    mon.close(2.0)
    rec = mon.least()
    assert rec.min_distance == pytest.approx(1.0, abs=1e-9) and rec.violation_s > 0


def test_a_long_wait_is_judged_in_bounded_pieces_with_the_same_verdict(monkeypatch):
    """One aircraft parked, another waiting to start at 3000 s: the loop then asks for the whole wait at once.
    It was evaluated in one piece (300 000 times per pair and a window loop quadratic in them: minutes and
    GBs for a start_time of hours); it is done in pieces of CHUNK_S, with the same distances and unsafe time."""
    from taxitest.traffic import separation

    tug = GroundVehicle(VehicleSpec("tug", ((-50, 5), (50, 5)), speed=5.0, start_time=2990.0, accel=10.0))
    mon = SeparationMonitor(["a"], {"tug": tug}, {("a", "tug"): 10.0})
    mon.add("a", 0.0, (0.0, 0.0))  # parked at the origin; the tug passes 5 m from it at about t = 3000 s
    sizes = []
    real = SeparationMonitor._evaluate
    monkeypatch.setattr(SeparationMonitor, "_evaluate", lambda self, rec, t: (sizes.append(t.size), real(self, rec, t)))
    mon.close(3050.0)
    assert max(sizes) <= separation.CHUNK_S / separation.GRID_S + 2
    rec = mon.pairs["a~tug"]
    assert rec.min_distance == pytest.approx(5.0, abs=1e-6)
    assert rec.violation_s == pytest.approx(2 * math.sqrt(10 ** 2 - 5 ** 2) / 5.0, abs=0.02)  # the chord at 5 m/s
    assert len(mon.windows) == pytest.approx(3050.0 / mon.window_s, abs=1)
    assert sum(row["a~tug"][1] for _, row in mon.windows) == pytest.approx(rec.violation_s)
