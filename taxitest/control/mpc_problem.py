"""The convex MPC-CBF QP written in cvxpy: the definition of the problem that taxitest.control.mpc_cbf solves.

ProblemShape holds every number that shapes the problem (horizon, bounds, weights, which Jacobian entries
vary and the constant rest, CBF rows); build_problem turns it into a DPP cvxpy Problem whose Parameters
and Variables carry the names the controller fills and reads:

    x0 (6)          the measured state                     z (6N)  x_1..x_N flat
    pa, pb (N, ·)   the varying entries of A_k, B_k         u (2N)  u_0..u_{N−1} flat
    c (N, 6)        the affine rest of the dynamics         s (rows N)  CBF slacks
    qxref (6N)      Q x_ref (scaled)                         x0v (6) x_0 (pinned to x0)
    rus (2N)        R u_ref (scaled)
    g0, b, f / g1   CBF rows: g0·x_k + f u_F,k (continuous) or + g1·x_{k+1} (discrete) + b + s ≥ 0

The cost is quad_form of the flat variables (so cvxpy adds no auxiliary variables) minus a
Parameter-weighted linear term: Σ (x − x_ref)ᵀQ(x − x_ref) up to a constant. The RK4 Jacobians are split
into entries that never change (constants) and entries that depend on the linearisation point
(Parameters, one column per entry over the horizon).

cvxpy is imported here only: a run whose compiled map is cached (taxitest.control.conic_map) never
imports this module's dependency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FORMAT = 1  # bump when the problem's written form changes in a way the shape below does not show


@dataclass(frozen=True)
class ProblemShape:
    """Every number that shapes the QP (and so its compiled map): nothing per step.

    horizon N; bounds from the model: force [N], torque [N m], yaw rate [rad/s], speed [m/s]; q, r the
    diagonal weights already divided by the cost scale, slack the scaled L1 weight of the CBF slacks, row_slack
    (when given) one scaled weight per CBF row instead (obstacle rows weighed apart from the corridor's);
    varying_a / varying_b the (row, col) entries of A_k / B_k that depend on the linearisation point,
    a_const / b_const the rest (6×6, 6×2 nested tuples); rows the CBF rows per step; discrete_cbf the
    row form."""

    horizon: int
    force_min: float
    force_max: float
    torque_min: float
    torque_max: float
    max_yaw_rate: float
    max_speed: float
    q: tuple[float, ...]
    r: tuple[float, ...]
    slack: float
    varying_a: tuple[tuple[int, int], ...]
    varying_b: tuple[tuple[int, int], ...]
    a_const: tuple[tuple[float, ...], ...]
    b_const: tuple[tuple[float, ...], ...]
    rows: int
    discrete_cbf: bool
    row_slack: tuple[float, ...] | None = None

    def key_material(self) -> dict:
        """The shape as plain JSON values, floats exactly (float.hex), for the map cache's key."""

        def exact(value):
            if isinstance(value, bool):
                return value
            if isinstance(value, float):
                if not math.isfinite(value):
                    raise ValueError(f"the MPC problem holds a value that is not finite: {value!r}")
                return value.hex()
            if isinstance(value, tuple):
                return [exact(v) for v in value]
            return value

        return {"format": FORMAT, **{k: exact(v) for k, v in self.__dict__.items()}}


def build_problem(shape: ProblemShape):
    """(problem, parameters {name: cp.Parameter}, variables {name: cp.Variable}) for the shape."""
    import cvxpy as cp

    n = shape.horizon
    a_const = np.array(shape.a_const)
    b_const = np.array(shape.b_const)
    x0_param = cp.Parameter(6, name="x0")
    x0 = cp.Variable(6, name="x0v")
    z = cp.Variable(6 * n, name="z")
    u = cp.Variable(2 * n, name="u")
    X = cp.reshape(z, (n, 6), order="C")  # x_1..x_N
    U = cp.reshape(u, (n, 2), order="C")
    prev = cp.vstack([cp.reshape(x0, (1, 6), order="C"), X[:-1]]) if n > 1 else cp.reshape(x0, (1, 6), order="C")
    pa = cp.Parameter((n, len(shape.varying_a)), name="pa")
    pb = cp.Parameter((n, len(shape.varying_b)), name="pb")
    c = cp.Parameter((n, 6), name="c")
    qxref = cp.Parameter(6 * n, name="qxref")
    params = {"x0": x0_param, "pa": pa, "pb": pb, "c": c, "qxref": qxref}
    variables = {"x0v": x0, "z": z, "u": u}
    cons = [x0 == x0_param]
    for i in range(6):
        rhs = prev @ a_const[i] + U @ b_const[i] + c[:, i]
        for col, (ii, j) in enumerate(shape.varying_a):
            if ii == i:
                rhs = rhs + cp.multiply(pa[:, col], prev[:, j])
        for col, (ii, j) in enumerate(shape.varying_b):
            if ii == i:
                rhs = rhs + cp.multiply(pb[:, col], U[:, j])
        cons.append(X[:, i] == rhs)
    cons += [U[:, 0] >= shape.force_min, U[:, 0] <= shape.force_max,
             U[:, 1] >= shape.torque_min, U[:, 1] <= shape.torque_max]
    cons += [X[:, 5] <= shape.max_yaw_rate, X[:, 5] >= -shape.max_yaw_rate,
             cp.norm(X[:, 2:4], 2, axis=1) <= shape.max_speed]
    cost = cp.quad_form(z, np.diag(np.tile(np.array(shape.q), n))) - 2.0 * (qxref @ z)
    params["rus"] = rus = cp.Parameter(2 * n, name="rus")  # R u_ref (zero unless input_reference)
    cost += cp.quad_form(u, np.diag(np.tile(np.array(shape.r), n))) - 2.0 * (rus @ u)
    rows = shape.rows
    if rows:
        s = cp.Variable(rows * n, name="s")  # no nonneg attribute: it would hide the variable from the map
        variables["s"] = s
        cons.append(s >= 0)
        if shape.row_slack is None:
            cost += shape.slack * cp.sum(s)
        else:  # obstacle rows weigh more: when both cannot hold, the corridor gives way, not the separation
            cost += cp.sum(cp.multiply(np.repeat(np.array(shape.row_slack), n), s))
        g0 = cp.Parameter((rows * n, 6), name="g0")  # on x_k
        b = cp.Parameter(rows * n, name="b")
        params.update(g0=g0, b=b)
        row_expr = cp.sum(cp.multiply(g0, cp.vstack([prev] * rows)), axis=1) + b
        if shape.discrete_cbf:
            g1 = cp.Parameter((rows * n, 6), name="g1")  # on x_{k+1}
            params["g1"] = g1
            row_expr += cp.sum(cp.multiply(g1, cp.vstack([X] * rows)), axis=1)
        else:
            f = cp.Parameter(rows * n, name="f")  # on u_F,k
            params["f"] = f
            row_expr += cp.multiply(f, cp.hstack([U[:, 0]] * rows))
        cons.append(row_expr + s >= 0)
    problem = cp.Problem(cp.Minimize(cost), cons)  # created in the order of the first form (ids shape the map)
    if not problem.is_dpp():
        raise RuntimeError("MPC-CBF problem is not DPP: it would be recompiled at every step")
    return problem, params, variables
