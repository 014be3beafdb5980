"""Why a sequence of airport nodes is or is not a route the aircraft can taxi (the turn graph's rules,
applied to one given path): used to explain how the shortest undirected path fails, and by tests."""

from __future__ import annotations

import math

import numpy as np

from taxitest.frames import wrap_angle
from taxitest.reference import LENGTH_EPS
from taxitest.routing.turn_graph import DirectedEdges


def turn_angles(xy: np.ndarray) -> np.ndarray:
    """|Δψ| [rad] at each intermediate point of a polyline (n, 2) [m]."""
    d = np.diff(xy, axis=0)
    theta = np.arctan2(d[:, 1], d[:, 0])
    return np.abs(wrap_angle(np.diff(theta)))


def route_violations(
    net: DirectedEdges,
    nodes: list[str],
    turn_radius_m: float,
    max_turn_deg: float,
    *,
    names: dict[str, str] | None = None,
    forbidden_runways: set[str] | None = None,
    line_up_theta: float | None = None,
) -> list[str]:
    """Each rule the path breaks, as a phrase ("a 127° turn at B3 > 120° limit"); [] when it is feasible.

    line_up_theta: the takeoff direction [rad] the route must be able to turn onto at its end.
    """
    label = (lambda i: names.get(i) or i) if names else (lambda i: i)
    index = {i: k for k, i in enumerate(net.ids)}
    directed = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(net.frm, net.to))}
    out = []
    ks = [index[i] for i in nodes]
    legs = []
    for a, b in zip(ks[:-1], ks[1:]):
        k = directed.get((a, b))
        if k is None:
            rev = directed.get((b, a)) is not None
            out.append(f"edge {label(net.ids[a])}→{label(net.ids[b])} is one-way the other way" if rev
                       else f"no edge {label(net.ids[a])}→{label(net.ids[b])}")
        elif forbidden_runways and net.runway[k] in forbidden_runways:
            out.append(f"edge {label(net.ids[a])}→{label(net.ids[b])} runs along runway {net.runway[k]}")
        legs.append(float(np.linalg.norm(net.xy[b] - net.xy[a])))
    xy = net.xy[ks]
    turns = turn_angles(xy) if len(ks) > 2 else np.zeros(0)
    used = np.zeros(len(legs))  # tangent length taken from each leg
    for i, turn in enumerate(turns, start=1):
        where = label(nodes[i])
        if nodes[i + 1] == nodes[i - 1]:
            out.append(f"a U-turn at {where}")
            continue
        deg = math.degrees(turn)
        if deg > max_turn_deg + 1e-9:
            out.append(f"a {deg:.0f}° turn at {where} > {max_turn_deg:g}° limit")
            continue
        t = turn_radius_m * math.tan(turn / 2)
        used[i - 1] += t
        used[i] += t
    for j, (need, have) in enumerate(zip(used, legs)):
        if need > have + LENGTH_EPS:
            out.append(
                f"the fillets of radius {turn_radius_m:g} m need {need:.1f} m of the {have:.1f} m leg "
                f"{label(nodes[j])}→{label(nodes[j + 1])}"
            )
    if line_up_theta is not None and len(ks) >= 2:
        last = xy[-1] - xy[-2]
        off = abs(wrap_angle(math.atan2(last[1], last[0]) - line_up_theta))
        if math.degrees(off) > max_turn_deg + 1e-9:
            out.append(
                f"it arrives at {label(nodes[-1])} {math.degrees(off):.0f}° off the takeoff direction "
                f"(> {max_turn_deg:g}°; lining up needs a U-turn)"
            )
    return out
