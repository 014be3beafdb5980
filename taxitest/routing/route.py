"""What a route query answers: the Route, its stand manoeuvres (Manoeuvre) and its resolved ends (Place).

Kept apart from the planner (taxitest.routing.planner, which imports networkx) so that a route read back
from the route cache (taxitest.routing.route_cache) needs neither networkx nor the turn graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from taxitest.airport.model import RunwayEnd
from taxitest.frames import theta_to_heading
from taxitest.reference import Reference, build_reference


@dataclass(frozen=True)
class Place:
    """A resolved start or goal: its airport node, and the runway end when it names one."""

    asked: str
    node: str
    runway_end: RunwayEnd | None = None
    takeoff_theta: float | None = None  # [rad] direction of the takeoff roll from that end
    runway: str | None = None  # the runway's name


@dataclass(frozen=True)
class Manoeuvre:
    """A part of a route that a tug, not the aircraft's engines, moves it along.

    kind: "pushback" (tail first from the stand to the pushback point, then the tail swing onto the
    first taxi leg), "tow_in" (from the spur's junction into the stand), and two last resorts when
    neither a forward exit nor a pushback keeps the turn rules: "pivot" (turned in place at the stand to
    face its spur) and "tow_out" (towed to the spur's junction and left facing the first taxi leg).
    Only the pushback is simulated; a run after a pivot or tow-out starts where it leaves the aircraft.
    xy: the waypoints of the tug's path [m] (joined by fillets of radius turn_radius_m), in the
    direction the aircraft moves; start_theta, end_theta: the aircraft's heading there [rad].
    """

    kind: str
    nodes: tuple[str, ...]
    names: tuple[str, ...]
    xy: np.ndarray
    turn_radius_m: float
    start_theta: float
    end_theta: float
    reason: str

    @property
    def length_m(self) -> float:
        """Length of the waypoint polyline [m] (the filleted path is a little shorter)."""
        return float(np.sum(np.linalg.norm(np.diff(self.xy, axis=0), axis=1)))

    def __str__(self) -> str:
        if self.kind == "pivot":
            return (f"pivot at {self.names[0]} from heading {_heading_deg(self.start_theta):.0f}° to "
                    f"{_heading_deg(self.end_theta):.0f}° ({self.reason}; not simulated)")
        verb = {"pushback": "pushback from", "tow_in": "tow-in from", "tow_out": "tow-out from"}[self.kind]
        via = f" via {', '.join(self.names[1:-1])}" if len(self.names) > 2 else ""
        late = "" if self.kind == "pushback" else "; not simulated"
        return (f"{verb} {self.names[0]}{via} to {self.names[-1]}, {self.length_m:.0f} m, heading "
                f"{_heading_deg(self.start_theta):.0f}° → {_heading_deg(self.end_theta):.0f}° ({self.reason}{late})")

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "nodes": list(self.nodes),
            "names": list(self.names),
            "xy_m": np.round(self.xy, 3).tolist(),
            "length_m": round(self.length_m, 3),
            "turn_radius_m": self.turn_radius_m,
            "start_heading_deg": round(_heading_deg(self.start_theta), 2),
            "end_heading_deg": round(_heading_deg(self.end_theta), 2),
            "reason": self.reason,
            "text": str(self),
        }


@dataclass(frozen=True)
class Route:
    """A turn-feasible route. Lengths [m], angles [deg], positions in the airport's local frame [m]."""

    start: str
    goal: str
    nodes: list[str]
    names: list[str]
    xy: np.ndarray
    length_m: float
    turn_angles_deg: list[float]
    turn_radius_m: float
    max_turn_deg: float
    undirected_nodes: list[str] | None
    undirected_length_m: float | None
    why: str  # how it differs from the shortest undirected path ("" when it is that path)
    takeoff_theta: float | None = None
    allowed_runways: frozenset[str] = field(default_factory=frozenset)
    taxi_span: tuple[int, int] = (0, 0)  # nodes[i:j] taxied under the turn rules (the rest: stand manoeuvres)
    manoeuvres: list[Manoeuvre] = field(default_factory=list)
    start_theta: float | None = None  # [rad] heading at the start: a stand's parked heading (None: the first leg's)
    goal_theta: float | None = None  # [rad] heading at the goal when the goal stand asks for one
    taxi_waypoints: np.ndarray | None = None  # what the reference follows, when it is not taxi_nodes' positions

    @property
    def taxi_nodes(self) -> list[str]:
        return self.nodes[self.taxi_span[0]:self.taxi_span[1]]

    @property
    def taxi_xy(self) -> np.ndarray:
        """Waypoints of the taxi part [m]: the taxi nodes, plus the corners that join a stand's parked
        heading and the point where a pushback leaves the aircraft."""
        if self.taxi_waypoints is not None:
            return self.taxi_waypoints
        return self.xy[self.taxi_span[0]:self.taxi_span[1]]

    @property
    def pushback(self) -> Manoeuvre | None:
        return next((m for m in self.manoeuvres if m.kind == "pushback"), None)

    @property
    def max_turn_taken_deg(self) -> float:
        return max(self.turn_angles_deg, default=0.0)

    def reference(self, speed: float, **profile) -> Reference:
        """The reference trajectory of the taxi part at speed [m/s] (keywords: see build_reference)."""
        return build_reference(self.taxi_xy, self.turn_radius_m, speed, **profile)

    def to_dict(self) -> dict:
        return {
            "start": self.start,
            "goal": self.goal,
            "nodes": self.nodes,
            "names": self.names,
            "xy_m": np.round(self.xy, 3).tolist(),
            "length_m": round(self.length_m, 3),
            "turn_angles_deg": [round(a, 2) for a in self.turn_angles_deg],
            "taxi_nodes": self.taxi_nodes,
            "taxi_waypoints_m": np.round(self.taxi_xy, 3).tolist(),
            "start_heading_deg": None if self.start_theta is None else round(_heading_deg(self.start_theta), 2),
            "goal_heading_deg": None if self.goal_theta is None else round(_heading_deg(self.goal_theta), 2),
            "manoeuvres": [m.to_dict() for m in self.manoeuvres],
            "turn_radius_m": self.turn_radius_m,
            "max_turn_deg": self.max_turn_deg,
            "undirected_nodes": self.undirected_nodes,
            "undirected_length_m": None if self.undirected_length_m is None else round(self.undirected_length_m, 3),
            "same_as_undirected": self.undirected_nodes == self.nodes,
            "why": self.why,
        }


def _heading_deg(theta: float) -> float:
    """Math angle [rad] -> true heading [deg], clockwise from north."""
    return float(theta_to_heading(theta))
