"""Run plots show what the verdict judges: the distance to p_ref(t) against w (not only cross-track),
clearances in metres, inputs in the descriptor's units with their bounds, v_ref. Checked on the
figures' data, on small synthetic logs with known answers."""

import math

import numpy as np
import pytest

from taxitest.aircraft import ModelParams, load_aircraft
from taxitest.obstacles import Obstacle
from taxitest.plotting.run_plots import (
    clearance_figure,
    inputs_figure,
    obstacle_clearance,
    plot_run,
    trajectory_figure,
    worst_distance,
)
from taxitest.reference import build_reference

W = 8.0


def lagging_log(n=101):
    """On the line all the way (cross-track 0) but 12 m behind p_ref(t) for t in [4, 6] s: outside the
    corridor although |d| ≤ w throughout (along-track lag)."""
    t = np.linspace(0.0, 10.0, n)
    lag = np.where((t >= 4.0) & (t <= 6.0), 12.0, 1.0)
    x = 3.0 * t - lag
    h = 0.5 * (W**2 - lag**2)
    return {
        "t": t.tolist(), "x": x.tolist(), "y": [0.0] * n, "vx": [3.0] * n, "vy": [0.0] * n, "theta": [0.0] * n,
        "cross_track": [0.0] * n, "tracking_error": lag.tolist(), "h_ref_min_hold": h.tolist(),
        "h_obs_min_hold": [math.nan] * n, "violation_s": np.where(h < 0, 0.1, 0.0).tolist(),
        "u_F": [1.0] * n, "u_tau": [0.0] * n, "phase": ["taxi"] * n,
    }


def _axis(fig, needle):
    return next(ax for ax in fig.axes if needle in ax.get_ylabel())


def test_worst_distance_inverts_the_corridor_barrier():
    log = {"t": [0.0, 1.0, 2.0], "h_ref_min_hold": [32.0, 0.0, -40.0]}
    np.testing.assert_allclose(worst_distance(log, W), [0.0, 8.0, 12.0])


def test_the_corridor_view_shows_a_lagging_run_outside_although_it_is_on_the_line():
    log = lagging_log()
    ref = build_reference(np.array([[0.0, 0.0], [40.0, 0.0]]), 5.0, 3.0)
    fig = trajectory_figure([("lagging", log)], ref, [], W)
    dist = _axis(fig, "p_ref(t)")
    assert max(float(np.nanmax(line.get_ydata())) for line in dist.get_lines()) == pytest.approx(12.0)
    assert any(line.get_ydata()[0] == W for line in dist.get_lines())  # the w line
    assert any("outside the corridor" in (c.get_label() or "") for c in dist.collections)
    cross = _axis(fig, "cross-track")
    assert cross is not dist


def test_a_missing_barrier_value_is_drawn_as_unsafe():
    log = lagging_log()
    log["h_ref_min_hold"][50] = math.nan
    ref = build_reference(np.array([[0.0, 0.0], [40.0, 0.0]]), 5.0, 3.0)
    dist = _axis(trajectory_figure([("run", log)], ref, [], W), "p_ref(t)")
    assert any("missing" in line.get_label() for line in dist.get_lines())


def test_clearances_are_in_metres():
    log = lagging_log()
    log["x"], log["y"] = [0.0] * len(log["t"]), [15.0] * len(log["t"])
    ob = Obstacle("o1", (0.0, 0.0), (0.0, 0.0), 10.0)
    np.testing.assert_allclose(obstacle_clearance(log, ob), 5.0)
    fig = clearance_figure([("run", log)], [ob], W)
    obs = _axis(fig, "p_o(t)")
    assert "[m]" in obs.get_ylabel()
    assert any(np.allclose(line.get_ydata(), 5.0) for line in obs.get_lines())
    margin = _axis(fig, "w −")
    assert min(float(np.nanmin(line.get_ydata())) for line in margin.get_lines()) == pytest.approx(W - 12.0)


@pytest.mark.parametrize("name,force,torque", [("737", "m/s²", "rad/s²"), ("c172p", "m/s²", "rad/s²"),
                                               ("unicycle", "N", "N m")])
def test_inputs_speak_the_descriptors_units_and_draw_bounds_and_v_ref(name, force, torque):
    aircraft = load_aircraft(name)
    assert aircraft.input_units == (force, torque)
    ref = build_reference(np.array([[0.0, 0.0], [40.0, 0.0]]), 5.0, 3.0)
    fig = inputs_figure(lagging_log(), ref, model=aircraft.model, units=aircraft.input_units)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert f"u_F [{force}]" in labels and f"u_τ [{torque}]" in labels
    u_f = _axis(fig, "u_F")
    levels = {round(float(line.get_ydata()[0]), 6) for line in u_f.get_lines() if len(set(line.get_ydata())) == 1}
    assert {round(aircraft.model.force_min, 6), round(aircraft.model.force_max, 6)} <= levels
    speed = _axis(fig, "speed")
    assert any(line.get_label() == "v_ref" for line in speed.get_lines())


def test_an_aircraft_with_its_real_mass_speaks_newtons():
    heavy = load_aircraft("737")
    import dataclasses

    heavy = dataclasses.replace(heavy, model=dataclasses.replace(heavy.model, mass=48_534.0, yaw_inertia=2.69e6))
    assert heavy.input_units == ("N", "N m")
    assert ModelParams().mass == 1.0


def test_plot_run_writes_the_three_figures(tmp_path):
    ref = build_reference(np.array([[0.0, 0.0], [40.0, 0.0]]), 5.0, 3.0)
    paths = plot_run(tmp_path, lagging_log(), ref, [], W, model=ModelParams(), units=("N", "N m"))
    assert [p.name for p in paths] == ["trajectory.png", "barriers.png", "inputs.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_worst_clearance_inverts_the_obstacle_barrier():
    log = {"t": [0.0, 1.0], "h_obs_min_hold": [0.5 * (15.0**2 - 10.0**2), 0.5 * (9.0**2 - 10.0**2)]}
    from taxitest.plotting.run_plots import worst_clearance

    np.testing.assert_allclose(worst_clearance(log, 10.0), [5.0, -1.0])
