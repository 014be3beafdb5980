"""Solve a DPP cvxpy problem by calling Clarabel directly with cvxpy's once-canonicalised data.

cvxpy compiles a DPP problem into an affine map from the parameter vector to the conic data
(P, q, A, b). problem.solve re-applies that map through general-purpose code and inverts the
whole reduction chain on every call, which costs several milliseconds for an MPC of a few
hundred variables, more than Clarabel itself. Here the map is taken from cvxpy once
(problem.get_problem_data) and applied per solve as one sparse matrix-vector product into a fixed
sparsity pattern; Clarabel's solver object is created once and then only updated with new data.

This uses cvxpy's ParamConicProg (reduced_A, q, param_id_to_col, var_id_to_col), which is not a
documented public API; tests compare the result against problem.solve.
"""

from __future__ import annotations

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones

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


class DirectClarabel:
    """Map the current values of a DPP problem's Parameters to Clarabel data and solve.

    values(variable) after solve() gives a Variable's value (in cvxpy's flattening, order 'F').
    settings: Clarabel settings by name (presolve is disabled so the data can be updated in place).
    """

    def __init__(self, problem: cp.Problem, settings: dict | None = None):
        if not problem.is_dpp():
            raise ValueError("DirectClarabel needs a DPP problem")
        data, _, _ = problem.get_problem_data(cp.CLARABEL)
        prog = data[cp.settings.PARAM_PROB]
        self._prog = prog
        self._params = [
            (prog.id_to_param[pid], col, prog.param_id_to_size[pid])
            for pid, col in prog.param_id_to_col.items()
            if pid in prog.id_to_param
        ]
        self._constant_col = prog.total_param_size
        prog.reduced_A.cache(keep_zeros=True)
        self._a_map = sp.csr_matrix(prog.reduced_A.reduced_mat)
        indices, indptr, shape = prog.reduced_A.problem_data_index
        self._n = shape[1] - 1
        self._m = shape[0]
        self._a_nnz = int(indptr[-2])  # the last column holds the offset b
        self._a_indices = np.asarray(indices[: self._a_nnz], dtype=np.int64)
        self._a_indptr = np.asarray(indptr[:-1], dtype=np.int64)
        self._b_rows = np.asarray(indices[self._a_nnz :], dtype=np.int64)
        self._q_map = sp.csr_matrix(prog.q)
        P, _, _, _, _ = prog.apply_parameters(quad_obj=True)
        self._P = sp.triu(sp.csc_matrix(P)).tocsc()  # no Parameter enters P here
        if prog.reduced_P.reduced_mat is not None and prog.reduced_P.reduced_mat.shape[1] > 1:
            if sp.csc_matrix(prog.reduced_P.reduced_mat)[:, :-1].nnz:
                raise ValueError("DirectClarabel supports Parameters in the constraints and the linear cost only")
        self._cones = dims_to_solver_cones(data["dims"])
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False
        self._settings.presolve_enable = False
        for key, value in (settings or {}).items():
            if not hasattr(self._settings, key):
                raise ValueError(f"unknown Clarabel setting {key!r}")
            setattr(self._settings, key, value)
        self._solver = None
        self._x = None
        self.iterations = 0
        self.solve_time = 0.0

    def _param_vector(self, values) -> np.ndarray:
        vec = np.zeros(self._constant_col + 1)
        vec[self._constant_col] = 1.0
        for param, col, size in self._params:
            value = param.value if values is None else values[param.id]
            if not isinstance(value, np.ndarray) or value.dtype != np.float64:
                value = np.asarray(value, dtype=float)
            vec[col : col + size] = value.ravel(order="F")
        return vec

    def data(self, values: dict | None = None):
        """(P, q, A, b) in Clarabel's form A x + s = b, s ∈ cones, for the Parameters' values, or for
        values: {parameter id: array} (which skips cvxpy's per-assignment validation)."""
        vec = self._param_vector(values)
        flat = self._a_map @ vec
        a = sp.csc_matrix((-flat[: self._a_nnz], self._a_indices, self._a_indptr), shape=(self._m, self._n))
        if not a.has_canonical_format:  # solve() updates A by its nonzero values in this order
            raise ValueError("DirectClarabel needs the conic A in canonical CSC form (sorted, no duplicates)")
        b = np.zeros(self._m)
        b[self._b_rows] = flat[self._a_nnz :]
        q = np.asarray(self._q_map @ vec).reshape(-1)[: self._n]
        return self._P, q, a, b

    def solve(self, values: dict | None = None) -> str:
        """Solve for the Parameters' values (or values, see data()); returns a cvxpy-style status."""
        if self._solver is None:
            P, q, a, b = self.data(values)
            self._solver = clarabel.DefaultSolver(P, q, a, b, self._cones, self._settings)
        else:
            # A's pattern is fixed and canonical (checked in data()), so only its nonzero values are
            # passed, and as lists: Clarabel reads a numpy array element by element (~5x slower than
            # a list), and building a scipy matrix per solve costs more than the map itself.
            vec = self._param_vector(values)
            flat = self._a_map @ vec
            b = np.zeros(self._m)
            b[self._b_rows] = flat[self._a_nnz :]
            q = (self._q_map @ vec)[: self._n]
            self._solver.update(q=q.tolist(), A=(-flat[: self._a_nnz]).tolist(), b=b.tolist())
        solution = self._solver.solve()
        self.iterations = solution.iterations
        self.solve_time = solution.solve_time
        status = _STATUS.get(str(solution.status), "solver_error")
        self._x = np.asarray(solution.x) if status in ("optimal", "optimal_inaccurate") else None
        return status

    def value(self, variable: cp.Variable) -> np.ndarray:
        """The variable's value from the last successful solve, shaped like the variable."""
        if self._x is None:
            raise RuntimeError("no solution available")
        col = self._prog.var_id_to_col[variable.id]
        return self._x[col : col + variable.size].reshape(variable.shape, order="F")
