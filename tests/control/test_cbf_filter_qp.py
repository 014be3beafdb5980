"""The closed-form PID-CBF filter against a generic QP solve (cvxpy + Clarabel) on many random rows.

Feasible rows: min ½‖u − u_nom‖² s.t. a_F u_F + b ≥ 0 for every row, u_min ≤ u ≤ u_max.
Infeasible rows (the documented policy): u_F in its bounds minimising Σ max(0, −(a_F u_F + b)), ties broken
towards the nominal force; solved generically as an LP for the least total violation, then the force
nearest the nominal among those within it.
"""

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import pytest

from taxitest.control.barrier_set import make_barriers
from taxitest.control.cbf_filter import CbfFilter
from taxitest.dynamics import ModelParams
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference

MAX_ROWS = 6
# Clarabel's default gap tolerance (1e-8) bounds a quadratic term's objective, so u_τ only to ~1e-4 next to
# the LP's larger objective; the reference solve of the relaxed problem asks for more.
TIGHT = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12}
STEP = 1e-9  # [N] how near the nominal force a tie may hide unseen


@dataclass(frozen=True)
class FixedRow:
    """A barrier whose condition is the given row a_F u_F + b ≥ 0 (no torque term, as every HOCBF row)."""

    name: str
    a_force: float
    b: float

    def condition(self, x, t, params):
        return np.array([self.a_force, 0.0]), self.b


class GenericSolve:
    """The filter's problem posed for a general solver, with Parameters so each case only re-solves.

    qp: min ½‖u − u_nom‖² s.t. the rows and bounds. least (when qp is infeasible): min Σ s s.t. the rows
    relaxed by s ≥ 0 and the bounds, plus ½(u_τ − u_τ,nom)², which leaves the force's problem alone.
    """

    def __init__(self):
        self.a = cp.Parameter(MAX_ROWS)
        self.b = cp.Parameter(MAX_ROWS)
        self.low = cp.Parameter(2)
        self.high = cp.Parameter(2)
        self.nominal = cp.Parameter(2)
        self.u = cp.Variable(2)
        self.slack = cp.Variable(MAX_ROWS)
        bounds = [self.u >= self.low, self.u <= self.high]
        rows = cp.multiply(self.a, self.u[0]) + self.b
        self.qp = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(self.u - self.nominal)), bounds + [rows >= 0])
        self.least = cp.Problem(cp.Minimize(cp.sum(self.slack) + 0.5 * cp.square(self.u[1] - self.nominal[1])),
                                bounds + [rows + self.slack >= 0, self.slack >= 0])

    def solve(self, rows, model: ModelParams, u_nom):
        """(u of the QP, None) when the rows can be met; else (u of the LP, the violation at its force)."""
        pad = MAX_ROWS - len(rows)
        self.a.value = np.array([r.a_force for r in rows] + [0.0] * pad)
        self.b.value = np.array([r.b for r in rows] + [1.0] * pad)  # padding rows always hold
        self.low.value = np.array([model.force_min, model.torque_min])
        self.high.value = np.array([model.force_max, model.torque_max])
        self.nominal.value = np.asarray(u_nom, dtype=float)
        self.qp.solve(solver=cp.CLARABEL)
        if self.qp.status == "optimal":
            return self.u.value.copy(), None
        assert self.qp.status == "infeasible", self.qp.status
        self.least.solve(solver=cp.CLARABEL, **TIGHT)
        assert self.least.status == "optimal", self.least.status
        force = float(np.clip(self.u.value[0], model.force_min, model.force_max))
        return self.u.value.copy(), total_violation(rows, force)


def total_violation(rows, force: float) -> float:
    return float(sum(max(0.0, -(r.a_force * force + r.b)) for r in rows))


def check_least_violation(rows, model, nominal: float, force: float, least: float):
    """force violates no more than the generic LP's answer, so it is a least-violation force; and the total
    violation V rises at once towards the nominal force, so (V being convex) every force nearer the nominal
    violates more: force is the documented tie-break, to within STEP."""
    assert total_violation(rows, force) <= least + 1e-12 * (1.0 + least)
    toward = float(np.sign(np.clip(nominal, model.force_min, model.force_max) - force))
    if toward != 0.0:  # else the nominal force (clipped) is itself a least-violation force
        assert total_violation(rows, force + toward * STEP) > total_violation(rows, force)


def random_case(rng):
    low = rng.uniform(-5.0, 0.0)
    model = ModelParams(force_min=low, force_max=low + rng.uniform(0.5, 10.0), torque_min=-rng.uniform(0.1, 5.0),
                        torque_max=rng.uniform(0.1, 5.0))
    rows = []
    for j in range(rng.integers(1, MAX_ROWS + 1)):
        kind = rng.random()
        a = 0.0 if kind < 0.1 else 1e-14 if kind < 0.15 else rng.normal(scale=2.0)
        rows.append(FixedRow(f"row{j}", a, rng.normal(scale=4.0)))
    return model, rows, rng.normal(scale=6.0, size=2)


@pytest.fixture(scope="module")
def generic():
    return GenericSolve()


def test_closed_form_equals_the_generic_qp_on_random_rows(generic):
    rng = np.random.default_rng(20240611)
    counts = {"feasible": 0, "infeasible": 0}
    for _ in range(400):
        model, rows, u_nom = random_case(rng)
        u, info = CbfFilter(model, rows).certify(np.zeros(6), u_nom, 0.0)
        u_qp, violation = generic.solve(rows, model, u_nom)
        assert u[1] == pytest.approx(u_qp[1], abs=1e-6)  # the torque: nominal clipped to its bounds
        assert model.force_min - 1e-12 <= u[0] <= model.force_max + 1e-12
        if violation is None:
            counts["feasible"] += 1
            assert info.feasible and info.status == "ok" and info.slack_applied == 0.0 and info.slack == 0.0
            assert u[0] == pytest.approx(u_qp[0], abs=1e-6)
            assert info.correction == pytest.approx(np.linalg.norm(u_qp - u_nom), abs=1e-6)
        else:
            counts["infeasible"] += 1
            assert not info.feasible and info.status == "infeasible_least_violation"
            check_least_violation(rows, model, u_nom[0], u[0], violation)
            assert info.slack_applied == pytest.approx(max(max(0.0, -(r.a_force * u[0] + r.b)) for r in rows))
    assert min(counts.values()) >= 100, counts  # both branches were exercised


def test_closed_form_equals_the_generic_qp_on_real_barrier_rows(generic):
    # The corridor and two obstacles' HOCBF rows at random states about a straight reference.
    model = ModelParams()
    reference = Reference.straight((0.0, 0.0), (200.0, 0.0), 3.0)
    obstacles = [Obstacle("a", (30.0, 3.0)), Obstacle("b", (32.0, -4.0), safe_distance=4.0)]
    barriers = make_barriers(reference, obstacles, w=8.0, alpha_ref=(1.0, 1.0), alpha_obs=(1.0, 1.0))
    rng = np.random.default_rng(7)
    outcomes = set()
    for _ in range(150):
        t = rng.uniform(0.0, 20.0)
        x = np.array([rng.uniform(0.0, 60.0), rng.uniform(-9.0, 9.0), *rng.normal(scale=2.0, size=2),
                      rng.uniform(-np.pi, np.pi), rng.normal()])
        rows = [FixedRow(b.name, float(a[0]), float(c)) for b in barriers for a, c in [b.condition(x, t, model)]]
        u_nom = rng.normal(scale=3.0, size=2)
        u, info = CbfFilter(model, barriers).certify(x, u_nom, t)
        u_qp, violation = generic.solve(rows, model, u_nom)
        outcomes.add(violation is None)
        if violation is None:
            np.testing.assert_allclose(u, u_qp, atol=1e-6)
        else:
            assert not info.feasible
            check_least_violation(rows, model, u_nom[0], u[0], violation)
    assert outcomes == {True, False}
