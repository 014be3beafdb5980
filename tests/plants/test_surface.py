"""Runway surface on real JSBSim: measured braking and side grip per condition, regions under single wheels."""

import math

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from taxitest.aircraft import load_aircraft  # noqa: E402
from taxitest.grip import braking_deceleration, lateral_grip  # noqa: E402
from taxitest.plants.surface import SurfaceRegion, SurfaceSpec  # noqa: E402

pytestmark = pytest.mark.jsbsim

# Measured (jsbsim 1.3.3; README "Runway surface"): full-brake deceleration 10 -> 2 m/s and the side grip at full
# nosewheel lock, as ratios to dry. The tyres' friction factor is 0.5 wet and 0.1 icy; the c172p's brakes do not
# lock its wheels on a dry runway (2.9 m/s² is below its tyres' 0.5 g), so wet costs it less than half.
BRAKE_RATIO = {("c172p", "wet"): 0.63, ("c172p", "icy"): 0.14, ("737", "wet"): 0.51, ("737", "icy"): 0.09}
SIDE_RATIO = {("c172p", "wet"): 0.53, ("c172p", "icy"): 0.12, ("737", "wet"): 0.50, ("737", "icy"): 0.07}
DRY_BRAKE = {"c172p": 2.93, "737": 6.58}  # [m/s²]


@pytest.mark.parametrize("name", ["c172p", "737"])
def test_wet_and_icy_brake_and_hold_the_turn_less_than_dry_by_the_measured_factors(name):
    aircraft = load_aircraft(name)
    dry = braking_deceleration(aircraft)
    assert dry == pytest.approx(DRY_BRAKE[name], rel=0.03)
    dry_side = lateral_grip(aircraft)
    for condition in ("wet", "icy"):
        surface = SurfaceSpec(condition=condition)
        ratio = braking_deceleration(aircraft, surface) / dry
        assert ratio < 1.0
        assert ratio == pytest.approx(BRAKE_RATIO[name, condition], abs=0.03)
        side = lateral_grip(aircraft, surface) / dry_side
        assert side == pytest.approx(SIDE_RATIO[name, condition], abs=0.04)


def test_a_free_friction_factor_of_one_is_the_dry_runway():
    aircraft = load_aircraft("c172p")
    assert braking_deceleration(aircraft, SurfaceSpec(friction_factor=1.0)) == braking_deceleration(aircraft)


def test_an_ice_patch_acts_only_where_the_wheels_are():
    """The braking run goes north from (0, 0) for ~190 m on ice (the c172p yaws ~25° on the way, unsteered): a
    patch over all of it brakes like the icy runway; the same ice 250 m east changes nothing."""
    aircraft = load_aircraft("c172p")
    dry = braking_deceleration(aircraft)
    icy = braking_deceleration(aircraft, SurfaceSpec(condition="icy"))
    over = SurfaceSpec(regions=(SurfaceRegion("ice", 0.1, polygon=((-150, -10), (150, -10), (150, 400), (-150, 400))),))
    away = SurfaceSpec(regions=(SurfaceRegion("ice", 0.1, center=(300.0, 0.0), radius=50.0),))
    assert braking_deceleration(aircraft, over) == pytest.approx(icy, rel=0.02)
    assert braking_deceleration(aircraft, away) == pytest.approx(dry, rel=1e-9)


def test_each_wheel_takes_the_surface_under_it():
    from taxitest.frames import LocalFrame
    from taxitest.interfaces import Pose
    from taxitest.plants.jsbsim_plant import JsbsimPlant

    # ice east of x = 0.5 m; the aircraft faces north at x = 0, so only its right main wheel (1.09 m right of the
    # centre line) stands on ice
    patch = SurfaceRegion("ice", 0.1, polygon=((0.5, -50.0), (50.0, -50.0), (50.0, 50.0), (0.5, 50.0)))
    plant = JsbsimPlant(load_aircraft("c172p"), LocalFrame(0.0, 0.0), 0.0, surface=SurfaceSpec(regions=(patch,)))
    plant.reset(Pose(0.0, 0.0, math.pi / 2))
    plant.step(np.zeros(2))
    factors = plant._surface.wheel_factors  # noqa: SLF001
    y = [plant.fdm[f"gear/unit[{i}]/y-position"] for i in range(3)]
    right = int(np.argmax(y))
    assert factors[right] == 0.1
    assert [f for i, f in enumerate(factors) if i != right] == [1.0, 1.0]
    assert plant.fdm[f"gear/unit[{right}]/static_friction_coeff"] == pytest.approx(0.08)
