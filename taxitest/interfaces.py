"""The contracts between the loop's parts: reference, plant, controller, sinks, and what passes between them.

The runner composes these; no part knows which concrete partner it talks to. All values are SI
in the airport's local ENU frame. The state vector is the paper's unicycle state
x = [p_x, p_y, v_x, v_y, θ, ω] ([m], [m/s], [rad], [rad/s]); a command is u = [u_F, u_τ]
([N] force along the heading, [N m] yaw torque, on the controller's model).

Protocols: Reference (what the controllers, barriers, the safety monitor and the plots ask of the
reference trajectory; taxitest.reference.Reference is the one in use), Plant, ActuatorPlant (a plant
that also takes actuator positions, for the HIL server's "actuators" mode), Controller, Sink.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from taxitest.frames import LocalFrame


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at time t. Fields are arrays (leading shape of t) when t is an array."""

    t: np.ndarray  # [s]
    p: np.ndarray  # (..., 2) position [m]
    theta: np.ndarray  # heading, unwrapped and continuous [rad]
    velocity: np.ndarray  # (..., 2) [m/s]
    acceleration: np.ndarray  # (..., 2) [m/s²]
    curvature: np.ndarray  # κ, signed, left turn positive [1/m]
    s: np.ndarray  # path length travelled [m]
    speed: np.ndarray  # ṡ [m/s]


class Reference(Protocol):
    """A time-stamped path: where the aircraft should be at time t, and where a point is along it."""

    length: float  # path length [m]
    duration: float  # time from start to end [s]

    def sample(self, t) -> ReferenceSample:
        """The reference at time(s) t [s]; held still before 0 and after duration."""
        ...

    def samples(self, dt: float) -> ReferenceSample:
        """The reference every dt [s] from 0 to duration (the last step may be shorter)."""
        ...

    def at_length(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position (..., 2) [m], heading [rad], curvature [1/m]) at path length(s) s [m]."""
        ...

    def project(self, point) -> tuple[float, float]:
        """(s along the path [m], signed cross-track distance [m], left positive) of the path's nearest point."""
        ...


@dataclass(frozen=True)
class Pose:
    """Where a plant starts: position [m], math heading θ [rad], speed along the heading [m/s]."""

    x: float
    y: float
    theta: float
    speed: float = 0.0


@dataclass
class PlantState:
    """What a plant reports after a step.

    x: unicycle-frame state of the tracked point; raw: plant-specific values for the log
    (throttle, brakes, steering, lat/lon...); status: None while healthy, else why the run must stop.
    """

    t: float
    x: np.ndarray
    raw: dict[str, float] = field(default_factory=dict)
    status: str | None = None


class Plant(Protocol):
    dt: float  # the plant's own step [s]

    def reset(self, pose: Pose) -> PlantState: ...

    def step(self, u: np.ndarray) -> PlantState:
        """Advance one plant step dt holding the command u."""
        ...

    def begin_hold(self) -> None:
        """The next step() starts a new hold of a command: the runner says so at every control step, also when
        the command equals the last one. A plant with inner loops over the command (the JSBSim adapter) restarts
        their references from the measured state; a plant that applies u as it is does nothing."""
        ...

    def close(self) -> None:
        """Release what the plant holds (a simulator instance); reset() may start it again."""
        ...


@dataclass(frozen=True)
class Actuators:
    """Actuator positions: throttle 0..1, brakes 0..1 per side, steering −1..1 (positive = nose right)."""

    throttle: float
    brake_left: float
    brake_right: float
    steering: float

    @staticmethod
    def clipped(throttle: float, brake_left: float, brake_right: float, steering: float) -> "Actuators":
        return Actuators(float(np.clip(throttle, 0.0, 1.0)), float(np.clip(brake_left, 0.0, 1.0)),
                         float(np.clip(brake_right, 0.0, 1.0)), float(np.clip(steering, -1.0, 1.0)))


@runtime_checkable
class ActuatorPlant(Plant, Protocol):
    """A plant that can also be driven by actuator positions, bypassing its force/torque command."""

    def hold_actuators(self, positions: Actuators | None) -> None:
        """Drive the following steps by these positions (step's u is then not used); None: by u again."""
        ...


@dataclass
class ControlInfo:
    """What a controller says about one step, logged per control step."""

    status: str = "ok"  # solver status or policy outcome, e.g. "optimal", "infeasible_brake"
    solve_ms: float = 0.0  # wall time of the whole step [ms]
    feasible: bool = True  # every CBF condition met without slack (the applied input's and the prediction's)
    # Largest slack on a CBF row in the row's units (m²/s²; discrete CBF: m²), 0 when none was needed, NaN when
    # the solve failed: on the prediction's rows (k ≥ 1), and on the applied input's rows (k = 0)
    slack: float = 0.0
    slack_applied: float = 0.0
    active: tuple[str, ...] = ()  # names of barriers whose condition was active (binding)
    correction: float = 0.0  # ‖u − u_nominal‖ for safety filters
    iterations: int = 0  # the step's outer iterations: SQP rounds (convex MPC-CBF), IPOPT iterations (nonlinear)


class Controller(Protocol):
    dt: float  # the controller's period [s]

    def make_step(self, t: float, x: np.ndarray) -> tuple[np.ndarray, ControlInfo]:
        """The command to hold for the next dt, given time [s] and the measured state."""
        ...


@dataclass(frozen=True)
class RunInfo:
    """Static facts about a run, given to sinks when it starts."""

    name: str
    frame: LocalFrame
    elevation_m: float  # ground elevation [m MSL]
    route_xy: np.ndarray  # (n, 2) waypoints of the planned route [m]
    start: Pose


@dataclass(frozen=True)
class StepRecord:
    """One control step, as logged and as streamed to sinks."""

    t: float
    x: np.ndarray
    u: np.ndarray
    p_ref: np.ndarray
    theta_ref: float
    h_ref: float
    h_obs_min: float
    cross_track: float
    info: ControlInfo
    raw: dict[str, float]
    x_est: np.ndarray | None = None  # the state the controller was given (the truth when sensors are perfect)


class Sink(Protocol):
    """Watches a run (MAVLink stream, tlog). A sink never changes the run."""

    def start(self, info: RunInfo) -> None: ...

    def update(self, record: StepRecord) -> None: ...

    def close(self) -> None: ...
