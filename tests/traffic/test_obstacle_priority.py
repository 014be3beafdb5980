"""When the corridor and an obstacle cannot both hold, obstacle_slack_weight decides which gives way.

A straight reference runs through a static obstacle: tracking it means hitting it. With one slack weight for
every row (the paper's problem) the MPC-CBF follows the reference through the obstacle; with the obstacle rows
weighing more, it stops at the safe distance and lets the reference go (traffic: separation before tracking).
"""

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.control.mpc_cbf import MpcCbf
from taxitest.interfaces import Pose
from taxitest.obstacles import Obstacle
from taxitest.plants.unicycle import UnicyclePlant
from taxitest.reference import Reference


def closest_approach(obstacle_slack_weight):
    model = load_aircraft("c172p").model
    reference = Reference.straight((0.0, 0.0), (300.0, 0.0), 3.0)
    wall = Obstacle("wall", (60.0, 0.0), safe_distance=10.0)
    mpc = MpcCbf(model, reference, [wall], horizon=20, dt=0.1, obstacle_slack_weight=obstacle_slack_weight)
    plant = UnicyclePlant(model, dt=0.01)
    state = plant.reset(Pose(0.0, 0.0, 0.0, 0.0))
    least = np.inf
    for k in range(300):
        u, _ = mpc.make_step(0.1 * k, state.x)
        for _ in range(10):
            state = plant.step(u)
            least = min(least, float(np.hypot(state.x[0] - 60.0, state.x[1])))
    lag = float(np.linalg.norm(state.x[:2] - reference.sample(30.0).p))
    return least, lag


def test_one_weight_for_all_rows_tracks_the_reference_through_the_obstacle():
    least, lag = closest_approach(None)
    assert least < 1.0 and lag < 5.0


def test_heavier_obstacle_rows_stop_at_the_safe_distance_and_let_the_reference_go():
    least, lag = closest_approach(1e9)
    assert least == pytest.approx(10.0, abs=0.01)
    assert lag > 30.0


def test_a_negative_obstacle_slack_weight_is_refused():
    model = load_aircraft("c172p").model
    with pytest.raises(ValueError, match="obstacle_slack_weight"):
        MpcCbf(model, Reference.straight((0, 0), (100, 0), 3.0), [], obstacle_slack_weight=-1.0)


@pytest.mark.slow
def test_the_nonlinear_mpc_takes_the_same_obstacle_slack_weight():
    """With IPOPT the weight acts the same way, though not to the metre: in this squeeze IPOPT runs out of
    iterations at times and the step falls back to the previous plan or the brake (N = 10: 2.4 m without the
    weight, 9.2 m with it, Δ = 10 m)."""
    pytest.importorskip("casadi", reason="CasADi (pip install -e '.[nlp]') runs the nonlinear MPC-CBF")
    from taxitest.control.nonlinear_mpc_cbf import NonlinearMpcCbf

    model = load_aircraft("c172p").model
    reference = Reference.straight((0.0, 0.0), (300.0, 0.0), 3.0)
    wall = Obstacle("wall", (60.0, 0.0), safe_distance=10.0)
    least = {}
    for weight in (None, 1e9):
        mpc = NonlinearMpcCbf(model, reference, [wall], horizon=10, dt=0.1, obstacle_slack_weight=weight)
        plant = UnicyclePlant(model, dt=0.01)
        state = plant.reset(Pose(0.0, 0.0, 0.0, 0.0))
        least[weight] = np.inf
        for k in range(300):
            u, _ = mpc.make_step(0.1 * k, state.x)
            for _ in range(10):
                state = plant.step(u)
                least[weight] = min(least[weight], float(np.hypot(state.x[0] - 60.0, state.x[1])))
    assert least[None] < 5.0 and least[1e9] > 8.0
