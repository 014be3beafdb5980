"""Loading of a JSBSim aircraft: a payload point mass (mass and CG shift) and the fuel on board.

The controller keeps designing on the descriptor's fixed model (calibrated at JSBSim's default
loading); this changes only the plant, which is what a loading mismatch study needs. The project's
aircraft copies (aircraft/jsbsim/*) end their mass_balance with a point mass "taxitest payload" of
zero weight at the CG; its weight and location are written before run_ic, so JSBSim's mass, CG and
inertia include it. The payload sits payload_forward_m ahead of and payload_right_m to the right of
the default CG; the CG moves by payload/(mass + payload) times that offset. fuel_fraction sets every
tank to that share of its capacity.
"""

from __future__ import annotations

from dataclasses import dataclass

from taxitest.errors import InputError
from taxitest.units import INCH, LB


@dataclass(frozen=True)
class LoadingSpec:
    """The scenario's [loading] table."""

    payload_kg: float = 0.0
    payload_forward_m: float = 0.0  # [m] ahead of the default CG
    payload_right_m: float = 0.0  # [m] right of the default CG
    fuel_fraction: float | None = None  # 0..1 of each tank's capacity; None = the model's own

    @property
    def is_default(self) -> bool:
        return self.payload_kg == 0.0 and self.fuel_fraction is None


def payload_index(fdm) -> int:
    """Index of the last point mass, the project's payload (InputError when the model has none)."""
    pm = fdm.get_property_manager()
    count = 0
    while pm.hasNode(f"inertia/pointmass-weight-lbs[{count}]"):
        count += 1
    if count == 0:
        raise InputError(
            "this JSBSim model has no point mass for a payload; use the project's copy in aircraft/jsbsim/"
        )
    return count - 1


def apply_loading(fdm, spec: LoadingSpec) -> None:
    """Write the payload and fuel before run_ic (the CG is read from the model as loaded so far)."""
    if spec.payload_kg:
        i = payload_index(fdm)
        if fdm[f"inertia/pointmass-weight-lbs[{i}]"] != 0.0:
            raise InputError(f"point mass {i} of this JSBSim model is not the project's empty payload mass")
        # structural frame: x aft, y right [in]; the default CG from the empty model with its own masses
        fdm[f"inertia/pointmass-location-X-inches[{i}]"] = fdm["inertia/cg-x-in"] - spec.payload_forward_m / INCH
        fdm[f"inertia/pointmass-location-Y-inches[{i}]"] = fdm["inertia/cg-y-in"] + spec.payload_right_m / INCH
        fdm[f"inertia/pointmass-location-Z-inches[{i}]"] = fdm["inertia/cg-z-in"]
        fdm[f"inertia/pointmass-weight-lbs[{i}]"] = spec.payload_kg / LB
    if spec.fuel_fraction is not None:
        pm = fdm.get_property_manager()
        i = 0
        while pm.hasNode(f"propulsion/tank[{i}]/contents-lbs"):
            capacity = _tank_capacity_lbs(fdm, i)
            fdm[f"propulsion/tank[{i}]/contents-lbs"] = spec.fuel_fraction * capacity
            i += 1


def _tank_capacity_lbs(fdm, i: int) -> float:
    """A tank's capacity [lb] from its current contents and fill percentage (JSBSim exposes no capacity)."""
    pct = fdm[f"propulsion/tank[{i}]/pct-full"]
    contents = fdm[f"propulsion/tank[{i}]/contents-lbs"]
    if pct <= 0.0:
        raise InputError(f"JSBSim tank {i} is empty in the model; its capacity cannot be read to set fuel_fraction")
    return contents / (pct / 100.0)
