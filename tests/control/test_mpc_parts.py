"""What the MPC controllers share (taxitest.control.mpc_parts): the observer's float form gives the array form's
estimate bit for bit."""

import numpy as np

from taxitest.control.mpc_parts import DisturbanceObserver
from taxitest.dynamics import ModelParams, rk4_step
from taxitest.frames import unwrap_near

MODEL = ModelParams(mass=1.5, yaw_inertia=1.2, friction=0.3)


def test_the_observer_estimate_is_the_array_forms_bit_for_bit():
    rng = np.random.default_rng(5)
    observer = DisturbanceObserver(MODEL, 0.1, 0.3)
    expected = np.zeros(2)
    x_prev = u_prev = None
    for k in range(30):
        x = rng.normal(size=6) * [50, 50, 3, 3, 4, 0.5]  # θ far from the remembered one: unwrapped
        if x_prev is not None:  # the array form: rk4_step of the unwrapped state, then the update on arrays
            start = x_prev.copy()
            start[4] = unwrap_near(start[4], x[4])
            predicted = rk4_step(start, u_prev, 0.1, MODEL, expected)
            expected = expected + 0.3 * MODEL.mass * (x[2:4] - predicted[2:4]) / 0.1
        got = observer.update(x)
        assert got.tobytes() == expected.tobytes(), k
        x_prev, u_prev = x, rng.normal(size=2) * [2, 3]
        observer.remember(x_prev, u_prev)
    assert np.all(expected != 0.0)
