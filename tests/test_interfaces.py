"""The seams of interfaces.py: a Reference of one's own serves the safety monitor and the barriers; a wrapped
plant is closed through its wrapper."""

import numpy as np
import pytest

from taxitest.barriers import reference_barrier
from taxitest.interfaces import ReferenceSample
from taxitest.perception import ObservedPlant
from taxitest.safety_monitor import SafetyMonitor


class Parked:
    """A Reference that is one point held still: not taxitest.reference.Reference, only its protocol."""

    length = 0.0
    duration = 10.0

    def __init__(self, xy):
        self.xy = np.asarray(xy, dtype=float)

    def sample(self, t) -> ReferenceSample:
        t = np.asarray(t, dtype=float)
        zero = np.zeros(t.shape)
        p = np.broadcast_to(self.xy, t.shape + (2,))
        return ReferenceSample(t, p, zero, np.zeros(t.shape + (2,)), np.zeros(t.shape + (2,)), zero, zero, zero)

    def samples(self, dt: float) -> ReferenceSample:
        return self.sample(np.arange(0.0, self.duration + dt / 2, dt))

    def at_length(self, s):
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(self.xy, s.shape + (2,)), np.zeros(s.shape), np.zeros(s.shape)

    def project(self, point):
        r = np.asarray(point, dtype=float) - self.xy
        return 0.0, float(np.hypot(*r)) * (1.0 if r[1] >= 0.0 else -1.0)


def test_a_reference_of_ones_own_serves_the_monitor_and_the_barrier():
    ref = Parked((10.0, 0.0))
    h_ref, h_obs, _ = SafetyMonitor(ref, (), 8.0).evaluate(np.array([0.0, 5.0]), np.array([[10.0, 3.0], [14.0, 0.0]]))
    np.testing.assert_allclose(h_ref, [0.5 * (64 - 9), 0.5 * (64 - 16)])  # ½(w² − ‖p − p_ref‖²)
    assert np.all(np.isinf(h_obs))
    x = np.array([10.0, 3.0, 0.0, 0.0, 0.0, 0.0])
    assert reference_barrier(ref, 8.0).h(x, 0.0) == pytest.approx(0.5 * (64 - 9))


def test_a_wrapped_plant_is_closed_through_its_wrapper():
    class Plant:
        dt = 0.01
        closed = 0

        def close(self):
            self.closed += 1

    inner = Plant()
    ObservedPlant(inner, perception=None).close()
    assert inner.closed == 1
