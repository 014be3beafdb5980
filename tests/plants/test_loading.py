"""Loading on real JSBSim: a payload point mass moves mass and CG as computed; fuel fraction sets the tanks."""

import math

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from taxitest.aircraft import load_aircraft  # noqa: E402
from taxitest.frames import LocalFrame  # noqa: E402
from taxitest.interfaces import Pose  # noqa: E402
from taxitest.plants.jsbsim_plant import JsbsimPlant  # noqa: E402
from taxitest.plants.loading import LoadingSpec  # noqa: E402

pytestmark = pytest.mark.jsbsim
LB = 0.45359237
INCH = 0.0254


def _plant(name, loading=None):
    p = JsbsimPlant(load_aircraft(name), LocalFrame(0.0, 0.0), 0.0, loading=loading)
    state = p.reset(Pose(0.0, 0.0, math.pi / 2))
    return p, state


@pytest.mark.parametrize("name, payload, forward, right", [("c172p", 150.0, 1.0, 0.3), ("737", 8000.0, -6.0, 0.0)])
def test_a_payload_adds_its_mass_and_moves_the_cg_by_its_share_of_the_offset(name, payload, forward, right):
    base, s0 = _plant(name)
    loaded, s1 = _plant(name, LoadingSpec(payload_kg=payload, payload_forward_m=forward, payload_right_m=right))
    m0 = base.fdm["inertia/weight-lbs"] * LB
    m1 = loaded.fdm["inertia/weight-lbs"] * LB
    assert m1 - m0 == pytest.approx(payload, rel=1e-6)
    share = payload / m1
    moved_fwd = -(loaded.fdm["inertia/cg-x-in"] - base.fdm["inertia/cg-x-in"]) * INCH
    moved_right = (loaded.fdm["inertia/cg-y-in"] - base.fdm["inertia/cg-y-in"]) * INCH
    assert moved_fwd == pytest.approx(share * forward, abs=1e-3)
    assert moved_right == pytest.approx(share * right, abs=1e-3)
    # still placed with its main-gear midpoint on the pose, and the heavier aircraft accelerates less
    assert math.hypot(s1.x[0], s1.x[1]) < 0.5
    for p in (base, loaded):
        p.override = (1.0, 0.0, 0.0)
        for _ in range(240):
            p.step(np.zeros(2))
    assert loaded._last_speed < base._last_speed  # noqa: SLF001


def test_fuel_fraction_sets_every_tank():
    p, _ = _plant("c172p", LoadingSpec(fuel_fraction=0.25))
    full, _ = _plant("c172p")
    i = 0
    while p.fdm.get_property_manager().hasNode(f"propulsion/tank[{i}]/contents-lbs"):
        assert p.fdm[f"propulsion/tank[{i}]/pct-full"] == pytest.approx(25.0, abs=0.01)
        i += 1
    assert i >= 1
    assert p.fdm["inertia/weight-lbs"] < full.fdm["inertia/weight-lbs"]


def test_no_loading_leaves_the_model_as_it_was():
    a, _ = _plant("c172p")
    b, _ = _plant("c172p", LoadingSpec())
    assert a.fdm["inertia/weight-lbs"] == b.fdm["inertia/weight-lbs"]
    assert a.fdm["inertia/cg-x-in"] == b.fdm["inertia/cg-x-in"]
