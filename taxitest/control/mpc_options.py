"""The MPC-CBF controller type (controller.type = "mpc_cbf"): its options and how a run builds it.

One set of options serves both solvers: solver = "clarabel" is the linearised, convex controller
(taxitest.control.mpc_cbf), "ipopt" the nonlinear one (taxitest.control.nonlinear_mpc_cbf, CasADi).
Both constructors take an MpcCbfOptions, so the defaults below are the only ones.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from taxitest.control.options import BarrierOptions
from taxitest.errors import InputError
from taxitest.options import option
from taxitest.registry import ControllerType

DEFAULT_Q = (1e3, 1e3, 1e3, 1e3, 1e3, 1e3)  # paper: Q = 10³ I (the authors' code weights θ by 10⁵)
DEFAULT_R = (1e3, 1e3)  # paper: R = 10³ I
SOLVERS = ("clarabel", "ipopt")  # a convex QP per linearisation | the nonlinear problem (needs CasADi)


@dataclass(frozen=True)
class MpcCbfOptions(BarrierOptions):
    horizon: int = option(20, low=1, high=200, doc="N, predicted steps")
    q_diag: tuple[float, ...] = option(DEFAULT_Q, low=0.0, high=1e12, doc="diagonal of Q, on x − x_ref")
    r_diag: tuple[float, ...] = option(DEFAULT_R, low=0.0, high=1e12, doc="diagonal of R (positive), on u")
    discrete_cbf: bool = option(False, doc="the discrete-time CBF h(x_k+1) ≥ (1 − γ) h(x_k) instead of the HOCBF")
    gamma: float = option(0.2, low=1e-6, high=1.0, doc="γ of the discrete-time CBF")
    slack_weight: float = option(1e6, low=0.0, high=1e12, doc="ρ, the L1 weight of the CBF rows' slack")
    observer_gain: float = option(0.0, low=0.0, high=1.0, doc="L of the disturbance observer (0: off, the paper's)")
    input_reference: bool = option(False, doc="penalise u − u_ref instead of the paper's u")
    solver: str = option("clarabel", choices=SOLVERS, doc="clarabel: linearised, convex; ipopt: nonlinear (CasADi)")
    sqp_iterations: int = option(1, low=1, high=100, doc="clarabel: most linearise-and-solve rounds per step")
    sqp_tolerance: float = option(1e-3, low=0.0, high=1e3,
                                  doc="[SI units] stop the rounds once no planned state or input moved by more")
    obstacle_slack_weight: float | None = option(None, low=0.0, high=1e15,
                                                 doc="slack weight of the obstacle rows (unset: slack_weight); "
                                                     "above it the corridor gives way first (traffic)")

    def problems(self) -> list[tuple[str, str]]:
        found = super().problems()
        if min(self.r_diag) <= 0:
            found.append(("r_diag", f"expected 2 positive numbers, got {list(self.r_diag)!r}"))
        if self.solver == "ipopt" and self.sqp_iterations != 1:
            found.append(("sqp_iterations", f"{self.sqp_iterations} applies to solver = \"clarabel\" (IPOPT solves the "
                                            "nonlinear problem to convergence); expected 1 or no sqp_iterations"))
        return found


def mpc_options(options: MpcCbfOptions | None, changes: dict) -> MpcCbfOptions:
    """options (default MpcCbfOptions()) with the keyword changes a constructor was given (TypeError for a name
    that is not an option)."""
    return dataclasses.replace(options or MpcCbfOptions(), **changes)


def check_problem(options: MpcCbfOptions, dt: float) -> None:
    """ValueError when the options make no problem (for callers that build a controller without the schema)."""
    if int(options.horizon) < 1 or not dt > 0:
        raise ValueError(f"horizon must be ≥ 1 and dt > 0, got {options.horizon}, {dt}")
    if options.discrete_cbf and not 0.0 < options.gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {options.gamma}")
    if options.obstacle_slack_weight is not None and not options.obstacle_slack_weight >= 0.0:
        raise ValueError(f"obstacle_slack_weight must be ≥ 0, got {options.obstacle_slack_weight}")
    if int(options.sqp_iterations) < 1 or not options.sqp_tolerance >= 0.0:
        raise ValueError(f"sqp_iterations must be ≥ 1 and sqp_tolerance ≥ 0, got {options.sqp_iterations}, "
                         f"{options.sqp_tolerance}")


def build(context, options: MpcCbfOptions):
    """The convex controller, or with solver = "ipopt" the nonlinear one."""
    arguments = dict(dt=context.dt, w=context.w, options=options)
    if options.solver == "ipopt":
        return _nonlinear(context.scenario)(context.model, context.reference, context.obstacles, **arguments)
    from taxitest.control.mpc_cbf import MpcCbf

    return MpcCbf(context.model, context.reference, context.obstacles, **arguments)


def _nonlinear(scenario):
    """The IPOPT MPC-CBF class; CasADi is an optional extra, so its absence is bad input, not a crash."""
    try:
        from taxitest.control.nonlinear_mpc_cbf import NonlinearMpcCbf
    except ModuleNotFoundError as exc:
        if exc.name != "casadi":
            raise
        raise InputError(
            f"{scenario.where('controller.solver')}: key controller.solver: \"ipopt\" needs CasADi, which is not "
            "installed; expected pip install -e '.[nlp]' (or solver = \"clarabel\")"
        ) from None
    return NonlinearMpcCbf


CONTROLLER = ControllerType("mpc_cbf", MpcCbfOptions, build)
