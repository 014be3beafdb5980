"""Solve a DPP problem's QP by calling Clarabel directly on its compiled map (taxitest.control.conic_map).

problem.solve re-applies cvxpy's map through general-purpose code and inverts the whole reduction chain
on every call, which costs several milliseconds for an MPC of a few hundred variables, more than
Clarabel itself. Here the parameter vector θ is a numpy array that the caller writes in place through
one view per Parameter; each solve evaluates only the data entries that depend on θ (the rest are
constants, written once; so are those on parameter values the caller holds, ClarabelQP.hold) and hands
them to Clarabel's solver object as a partial update, in the same
floats cvxpy's map gives (its CSR sums, from 0, in order). Clarabel is created once, on the first
solve, with presolve off so that its data can be updated; an update reapplies the equilibration of
that first data. The first update is whole (see solve()), so the data Clarabel solves are, bit for bit,
those of updating every entry every time.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np

from taxitest.control.conic_map import ConicMap

ACCEPTED = ("optimal", "optimal_inaccurate")
# Clarabel status -> the cvxpy status names the controllers report
_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "max_iterations",
    "MaxTime": "max_time",
    "NumericalError": "numerical_error",
    "InsufficientProgress": "insufficient_progress",
}
_CONES = {"zero": clarabel.ZeroConeT, "nonneg": clarabel.NonnegativeConeT, "soc": clarabel.SecondOrderConeT}


@dataclass(frozen=True)
class _Csc:
    """What Clarabel reads of a CSC matrix (scipy's attribute names), without scipy."""

    data: list
    indices: list
    indptr: list
    shape: tuple[int, int]
    has_canonical_format: bool = True


def clarabel_settings(options: dict | None) -> "clarabel.DefaultSettings":
    """Clarabel settings by name (verbose and presolve off: the data are updated in place)."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    for key, value in (options or {}).items():
        if not hasattr(settings, key):
            raise ValueError(f"unknown Clarabel setting {key!r}")
        setattr(settings, key, value)
    return settings


class ClarabelQP:
    """The QP of a ConicMap for the parameter vector θ, solved by Clarabel.

    view(name) is the writable array of a Parameter's values (its shape; a view into θ). After solve(),
    value(name) gives a Variable's value (flat, in cvxpy's order) from the solution.
    """

    def __init__(self, conic: ConicMap, settings: dict | None = None):
        self.conic = conic
        self.theta = np.zeros(conic.param_size + 1)
        self.theta[-1] = 1.0  # the map's constant column
        self._views = {name: self.theta[col: col + int(np.prod(shape, dtype=np.int64))].reshape(shape, order="F")
                       for name, (col, shape) in conic.params.items()}
        self._term_entry = np.repeat(np.arange(conic.a_nnz + conic.m + conic.n), np.diff(conic.map_ptr))
        self._select(conic.map_col != conic.param_size)  # the terms on a parameter
        self._settings = clarabel_settings(settings)
        self._cones = [_CONES[kind](dim) for kind, dim in conic.cones]
        self._solver = None
        self._updated = False  # a whole update has been made since set-up
        self._x: np.ndarray | None = None
        self.iterations = 0

    def _select(self, free_terms: np.ndarray) -> None:
        """The data entries a partial update writes: those with a term in free_terms (a mask over the map's
        terms), each evaluated from all its terms."""
        c = self.conic
        counts = np.diff(c.map_ptr)
        varying = np.zeros(len(counts), dtype=bool)
        varying[self._term_entry[free_terms]] = True
        self._varying = np.flatnonzero(varying)
        terms = np.isin(self._term_entry, self._varying)
        self._v_col = c.map_col[terms]
        self._v_coef = c.map_coef[terms]
        # one term per varying entry (the MPC's map): its value is coef θ[col] (+ 0, as a sum from 0 makes it)
        self._single = bool(np.all(counts[self._varying] == 1))
        self._v_entry = np.searchsorted(self._varying, self._term_entry[terms])
        a_nnz, m = c.a_nnz, c.m
        self._cut = (int(np.searchsorted(self._varying, a_nnz)), int(np.searchsorted(self._varying, a_nnz + m)))
        i, j = self._cut
        self._splits = (slice(0, i), slice(i, j), slice(j, None))
        self._a_index = self._varying[:i].tolist()
        self._b_index = (self._varying[i:j] - a_nnz).tolist()
        self._q_index = (self._varying[j:] - a_nnz - m).tolist()

    def hold(self, held: dict[str, np.ndarray]) -> None:
        """Leave out of the partial updates the data entries that depend only on held parameter values and
        constants: held maps a Parameter's name to a mask of its shape (True: that value stays as it is now,
        the caller's promise). Before the first solve only, so Clarabel's data hold those values from set-up
        on and are, bit for bit, those of updating every entry. Fewer entries make each update cheaper."""
        if self._solver is not None:
            raise RuntimeError("hold() must come before the first solve")
        fixed = np.zeros(self.theta.size, dtype=bool)
        fixed[-1] = True  # the constant column
        for name, mask in held.items():
            col, shape = self.conic.params[name]
            fixed[col: col + mask.size] = np.broadcast_to(mask, shape).reshape(-1, order="F")
        self._select(~fixed[self.conic.map_col])

    def view(self, name: str) -> np.ndarray:
        return self._views[name]

    def data(self):
        """(P, q, A, b) for the current θ as (P_csc, q, A_csc, b) with numpy arrays; CSC as (data, indices, indptr)."""
        c = self.conic
        flat = np.bincount(self._term_entry, weights=c.map_coef * self.theta[c.map_col],
                           minlength=c.a_nnz + c.m + c.n)
        a = -flat[: c.a_nnz]
        b = flat[c.a_nnz: c.a_nnz + c.m]
        q = flat[c.a_nnz + c.m:]
        return (c.p_data, c.p_indices, c.p_indptr), q, (a, c.a_indices, c.a_indptr), b

    def _varying_values(self) -> np.ndarray:
        if self._single:
            values = self._v_coef * self.theta[self._v_col]
            values += 0.0  # a CSR sum starts from +0: a product −0 becomes +0, as in cvxpy's map
        else:
            values = np.bincount(self._v_entry, weights=self._v_coef * self.theta[self._v_col],
                                 minlength=len(self._varying))
        i = self._cut[0]
        np.negative(values[:i], out=values[:i])
        return values

    def solve(self) -> str:
        """Solve for the current θ; returns a cvxpy-style status."""
        if self._solver is None:
            c = self.conic
            (pd, pi, pp), q, (ad, ai, ap), b = self.data()
            P = _Csc(pd.tolist(), pi.tolist(), pp.tolist(), (c.n, c.n))
            A = _Csc(ad.tolist(), ai.tolist(), ap.tolist(), (c.m, c.n))
            self._solver = clarabel.DefaultSolver(P, q.tolist(), A, b.tolist(), self._cones, self._settings)
        elif not self._updated:
            # the first update is whole: Clarabel's set-up equilibrates its data in rounds, an update writes
            # value × (total scaling); after one whole update every constant entry is in that form, so the
            # partial updates that follow leave exactly the data a whole update would give
            _, q, (a, _, _), b = self.data()
            self._solver.update(q=q.tolist(), A=a.tolist(), b=b.tolist())
            self._updated = True
        else:
            # lists, not arrays: Clarabel reads a numpy array element by element (~5x slower than a list)
            values = self._varying_values()
            a, b, q = self._splits
            self._solver.update(A=(self._a_index, values[a].tolist()), b=(self._b_index, values[b].tolist()),
                                q=(self._q_index, values[q].tolist()))
        solution = self._solver.solve()
        self.iterations = solution.iterations
        status = _STATUS.get(str(solution.status), "solver_error")
        self._x = np.array(solution.x, dtype=float) if status in ACCEPTED else None
        return status

    def resolve(self) -> None:
        """Solve the same data once more, nothing updated or kept (a benchmark's floor: Clarabel alone)."""
        self._solver.solve()

    def value(self, name: str) -> np.ndarray:
        """The variable's value from the last successful solve (flat, cvxpy's order)."""
        if self._x is None:
            raise RuntimeError("no solution available")
        col, size = self.conic.variables[name]
        return self._x[col: col + size]

    @property
    def solution(self) -> np.ndarray | None:
        """The whole primal solution of the last successful solve, None after a failure."""
        return self._x
