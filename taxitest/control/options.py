"""The options every controller type has, and the barrier options of the CBF controllers (taxitest.options).

ControllerCommon holds the [controller] keys that mean the same for every type: the rate, the corridor
half-width w (the safety monitor judges with it, whatever the controller), and which obstacles the
controller is given. BarrierOptions are the class-K gains of the HOCBF conditions that MPC-CBF and PID-CBF
both enforce.
"""

from __future__ import annotations

from dataclasses import dataclass

from taxitest.options import option


@dataclass(frozen=True)
class ControllerCommon:
    rate_hz: float = option(10.0, low=0.1, high=1000.0, doc="[Hz] control rate; the controller's dt is 1 / rate_hz")
    w: float = option(8.0, low=0.01, high=100.0,
                      doc="[m] corridor half-width: the reference barrier's and the safety monitor's")
    obstacle_cbf: bool = option(True, doc="the controller is given the obstacles (false: it does not see them)")
    obstacle_margin: float = option(0.0, low=0.0, high=50.0,
                                    doc="[m] the controller keeps Δ + margin; safety is still judged with Δ")


@dataclass(frozen=True)
class BarrierOptions:
    alpha_ref: tuple[float, float] = option((10.0, 10.0), low=0.0, high=1e4,
                                            doc="[1/s] (α0, α1) of the corridor barrier's HOCBF condition")
    alpha_obs: tuple[float, float] = option((10.0, 10.0), low=0.0, high=1e4,
                                            doc="[1/s] (α0, α1) of each obstacle barrier's HOCBF condition")
    reference_cbf: bool = option(True, doc="enforce the corridor barrier")

    def problems(self) -> list[tuple[str, str]]:
        return [(key, f"{list(alphas)} must be positive class-K gains; expected both > 0")
                for key, alphas in (("alpha_ref", self.alpha_ref), ("alpha_obs", self.alpha_obs)) if min(alphas) <= 0]
