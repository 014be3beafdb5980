"""Aircraft descriptors (NAME.toml, found as taxitest.resources says): what routing, the controller's model
and the plant need.

Sections:
  [aircraft]  name, description, wingspan_m, length_m (the footprint, for traffic's safe distances),
              jsbsim_model ("" for the pure unicycle)
  [routing]   turn_radius_m q [m] of the reference fillets, max_turn_deg: largest heading change at a node,
              pushback_radius_m: the tightest radius a tug turns it through on a pushback [m] (default q)
  [model]     the paper's unicycle parameters the controller designs on: mass m [kg], yaw_inertia I [kg m²],
              friction f0 [N s/m] (linear drag), force_min/max u_F [N], torque_min/max u_τ [N m],
              max_yaw_rate [rad/s], max_speed [m/s]; a key left out keeps taxitest.dynamics.ModelParams'
              default (the paper's unicycle)
  [jsbsim]    plant-side data (wheelbase, steering limit, adapter maps and gains); read by the JSBSim plant
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from taxitest.dynamics import ModelParams, model_bounds
from taxitest.errors import InputError, nearest_choice
from taxitest.resources import find_named, known_names, search_folders, searched
from taxitest.toml_input import Table, read_toml


@dataclass(frozen=True)
class Routing:
    turn_radius_m: float
    max_turn_deg: float
    pushback_radius_m: float | None = None  # [m]; None: turn_radius_m


@dataclass(frozen=True)
class Aircraft:
    name: str
    description: str
    wingspan_m: float
    jsbsim_model: str
    routing: Routing
    model: ModelParams
    jsbsim: dict = field(default_factory=dict)
    path: Path | None = None
    length_m: float = 0.0

    @property
    def input_units(self) -> tuple[str, str]:
        """Units of u_F and u_τ on this descriptor's model. An aircraft (jsbsim_model set) whose [model]
        has m = I = 1 is calibrated per unit mass (as `taxitest calibrate` writes it): u_F is a force
        per unit mass [m/s²] and u_τ a torque per unit inertia [rad/s²]. Otherwise (the paper's
        unicycle with m in kg, or an aircraft with its real mass) they are [N] and [N m]."""
        if self.jsbsim_model and self.model.mass == 1.0 and self.model.yaw_inertia == 1.0:
            return "m/s²", "rad/s²"
        return "N", "N m"


def bounds_problem(model: ModelParams) -> str | None:
    """Why a model's actuator bounds cannot be (None: they can)."""
    if model.force_min >= model.force_max or model.torque_min >= model.torque_max:
        return "force_min/torque_min must be below force_max/torque_max"
    return None


def read_model(table: Table, base: ModelParams, source: str) -> ModelParams:
    """[model] values over base, each within its ModelParams bounds (dynamics.model_bounds), and the bounds' order."""
    bounds = model_bounds().items()
    values = {k: table.take(k, float, getattr(base, k), low=low, high=high) for k, (low, high) in bounds}
    table.finish()
    model = ModelParams(**values)
    problem = bounds_problem(model)
    if problem:
        raise InputError(f"{source}: key {table.prefix}: {problem}")
    return model


def available() -> list[str]:
    """Names of the aircraft descriptors on the search path (see taxitest.resources)."""
    return known_names("aircraft", ".toml", marker=b"[aircraft]")


def resolve_path(name_or_path: str) -> Path:
    """A descriptor by path (ending .toml), or by name: NAME.toml in the working folder, in TAXITEST_PATH,
    then the bundled aircraft; unknown names are an InputError."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and (path.exists() or "/" in name_or_path or "\\" in name_or_path):
        return path
    found = find_named(name_or_path, "aircraft", ".toml")
    if found is not None:
        return found
    names = available()
    hint = nearest_choice(name_or_path, names)
    extra = f"did you mean {hint!r}? " if hint else ""
    raise InputError(
        f"unknown aircraft {name_or_path!r}: no {name_or_path}.toml in {searched('aircraft')}; "
        f"{extra}known aircraft: {', '.join(names)}"
    )


def jsbsim_model_root(model: str, descriptor: Path | None = None) -> Path | None:
    """The folder holding MODEL/MODEL.xml for a JSBSim model: jsbsim/ beside the descriptor, then jsbsim/
    in the search path's aircraft folders (the bundled copies last); None: use JSBSim's own aircraft."""
    folders = [descriptor.parent / "jsbsim"] if descriptor is not None else []
    folders += [folder / "jsbsim" for folder in search_folders("aircraft")]
    for root in folders:
        if (root / model / f"{model}.xml").is_file():
            return root
    return None


def load_aircraft(name_or_path: str) -> Aircraft:
    """An aircraft descriptor by name or path (see resolve_path), checked."""
    path = resolve_path(name_or_path)
    top = Table(read_toml(path), str(path))
    head = top.table("aircraft", required=True)
    name = head.take("name", str)
    description = head.take("description", str, "")
    wingspan = head.take("wingspan_m", float, low=0.0)
    length = head.take("length_m", float, 0.0, low=0.0)
    jsbsim_model = head.take("jsbsim_model", str, "")
    head.finish()

    rt = top.table("routing", required=True)
    routing = Routing(
        turn_radius_m=rt.take("turn_radius_m", float, low=0.1),
        max_turn_deg=rt.take("max_turn_deg", float, low=0.0, high=179.0),
        pushback_radius_m=rt.take("pushback_radius_m", float, None, low=0.1),
    )
    push = routing.pushback_radius_m
    if push is not None and not (math.isfinite(push) and push <= routing.turn_radius_m):
        rt.fail("pushback_radius_m", f"{push!r} m; expected a radius from 0.1 m to turn_radius_m "
                f"({routing.turn_radius_m:g} m): a tug turns the aircraft at least as tightly as it taxis")
    rt.finish()

    model = read_model(top.table("model", required=True), ModelParams(), str(path))
    jsbsim = top.take("jsbsim", dict, {})
    top.finish()
    return Aircraft(name, description, wingspan, jsbsim_model, routing, model, jsbsim, path, length)
