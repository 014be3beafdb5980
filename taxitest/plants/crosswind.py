"""Wind on the JSBSim plant: which model applies it, and the side-force model of our own.

Three modes (WindSpec.mode):

- "none": calm air.
- "jsbsim": JSBSim's atmosphere wind (atmosphere/wind-north-fps, wind-east-fps). Its aerodynamic
  model then sees the relative wind. Valid for a headwind or tailwind and for a crosswind component
  up to about 2 m/s at taxi speed: beyond that the aero model is evaluated near 90° sideslip, far
  outside its data, and produces unphysical forces (at rest in 10 kt of crosswind the c172p is pushed
  FORWARD with 312 lbf, eight times its rolling friction; notes/jsbsim.md).
- "side_force": our own quasi-steady wind load on the airframe, applied through the
  external_reactions force "wind" of the project's aircraft copies (aircraft/jsbsim/*). With the
  air velocity relative to the aircraft in body axes (x forward, y right) a = w − v [m/s]:

      F_x = ½ ρ C_x A_front |a_x| a_x          F_y = ½ ρ C_y A_side |a_y| a_y

  applied at the centre of lateral area (aft of the CG, see the aircraft XML), so the side force
  also yields the weathervane yaw moment N = −F_y (x_cp − x_cg). C_x = 0.6 and C_y = 1.0 are
  bluff-body values for a fuselage-and-fin side view; A_side/A_front come from the descriptor's
  [jsbsim] table. Valid for any crosswind at taxi speed (it is what the aero model cannot do),
  not for flight.
- "constant_force": a prescribed constant force [N] in the local frame (x east, y north), the
  paper's "constant crosswind", applied at the same point. Valid as a disturbance study, not as
  physics.

The wind direction is given the aviation way: `from_deg` is where the wind blows FROM (true, deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.errors import InputError
from taxitest.units import FT, LBF

MODES = ("none", "jsbsim", "side_force", "constant_force")
RHO_SEA_LEVEL = 1.225  # [kg/m³]
C_SIDE = 1.0  # side-force coefficient on the side area [-]
C_FRONT = 0.6  # drag coefficient on the frontal area [-]


@dataclass(frozen=True)
class WindSpec:
    """How wind acts on the JSBSim plant. speed [m/s], from_deg [deg true]; constant_force applies
    force_xy [N] plus mass × accel_xy [m/s²] (the latter carries a unit-mass model's disturbance force
    over as the same acceleration on the real aircraft)."""

    mode: str = "none"
    speed: float = 0.0
    from_deg: float = 0.0
    force_xy: tuple[float, float] = (0.0, 0.0)
    accel_xy: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        if self.mode not in MODES:
            raise InputError(f"wind mode {self.mode!r} is not one of {', '.join(MODES)}")
        if not (math.isfinite(self.speed) and 0.0 <= self.speed <= 40.0):
            raise InputError(f"wind speed {self.speed!r} m/s is out of range; expected 0 to 40")
        if not all(math.isfinite(f) for f in (*self.force_xy, *self.accel_xy)):
            raise InputError(f"wind force {self.force_xy!r} N and acceleration {self.accel_xy!r} m/s² must be finite")

    def velocity_local(self) -> np.ndarray:
        """Air-mass velocity [m/s] in the local frame (x east, y north): it blows towards from_deg + 180°."""
        to = math.radians(self.from_deg + 180.0)
        return self.speed * np.array([math.sin(to), math.cos(to)])


def local_to_body(x: float, y: float, theta: float) -> tuple[float, float]:
    """A horizontal vector (x, y) in the local frame -> body axes (x forward, y right) for math heading θ [rad],
    plain floats: (c x + s y, −(−s x + c y)), c, s = cos θ, sin θ (the plant converts its wind load every step)."""
    c, s = math.cos(theta), math.sin(theta)
    return c * x + s * y, -(-s * x + c * y)


class WindApplier:
    """Writes a WindSpec into one FGFDMExec: once at start (jsbsim mode) or every step (force modes)."""

    def __init__(self, spec: WindSpec, side_area: float, front_area: float, mass_kg: float = 0.0):
        self.spec = spec
        constant = np.asarray(spec.force_xy, float) + mass_kg * np.asarray(spec.accel_xy, float)
        self._constant = (float(constant[0]), float(constant[1]))  # [N] local frame
        self.side_area = side_area
        self.front_area = front_area
        # F = ½ ρ C A |a| a, the product taken left to right: its first four factors once
        self._k_front = 0.5 * RHO_SEA_LEVEL * C_FRONT * front_area  # [kg/m]
        self._k_side = 0.5 * RHO_SEA_LEVEL * C_SIDE * side_area  # [kg/m]
        w_local = spec.velocity_local()
        self._w_local = (float(w_local[0]), float(w_local[1]))  # [m/s]
        self.force_body = (0.0, 0.0)  # last applied load [N], body axes, for the log
        self._nodes_of = None  # the FGFDMExec whose setters are cached
        self._setters_cached: tuple = ()

    def start(self, fdm) -> None:
        w = self._w_local if self.spec.mode == "jsbsim" else (0.0, 0.0)
        fdm["atmosphere/wind-north-fps"] = w[1] / FT
        fdm["atmosphere/wind-east-fps"] = w[0] / FT
        fdm["external_reactions/wind/magnitude"] = 0.0

    def update(self, fdm, theta: float, v_local) -> None:
        """Set this step's external force from the heading θ [rad] and CG velocity v_local [m/s] (x, y); the air
        velocity relative to the aircraft is w − v."""
        mode = self.spec.mode
        if mode == "side_force":
            w = self._w_local
            ax, ay = local_to_body(w[0] - v_local[0], w[1] - v_local[1], theta)
            fx, fy = self._k_front * abs(ax) * ax, self._k_side * abs(ay) * ay
        elif mode == "constant_force":
            fx, fy = local_to_body(*self._constant, theta)
        else:
            return
        self.force_body = (fx, fy)
        magnitude = float(np.hypot(fx, fy))  # numpy's hypot: math.hypot rounds differently in the last bit
        if self._nodes_of is not fdm:
            self._cache_setters(fdm)
        set_magnitude, set_x, set_y, set_z = self._setters_cached
        set_magnitude(magnitude / LBF)
        if magnitude > 0.0:
            set_x(fx / magnitude)
            set_y(fy / magnitude)
            set_z(0.0)

    def _cache_setters(self, fdm) -> None:
        """The wind force's property setters in this FGFDMExec, looked up once (fdm["name"] = v looks the name
        up on every write)."""
        pm = fdm.get_property_manager()
        self._setters_cached = tuple(pm.get_node(f"external_reactions/wind/{name}").set_double_value
                                     for name in ("magnitude", "x", "y", "z"))
        self._nodes_of = fdm
