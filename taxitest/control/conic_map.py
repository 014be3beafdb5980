"""The compiled map of a DPP cvxpy problem, from its parameter vector to Clarabel's data, as plain arrays.

cvxpy compiles a DPP problem into an affine map from the parameter vector θ (each Parameter's values in
Fortran order at its column, and a trailing 1) to the conic data: P, q, A and b of
min ½xᵀPx + qᵀx s.t. A x + s = b, s ∈ cones. ConicMap keeps that map as numpy arrays (read once from
cvxpy's ParamConicProg: reduced_A, q, param_id_to_col, var_id_to_col, which are not a documented
public API; tests compare against problem.solve) so that a run can evaluate it without cvxpy, and
saves and loads it as one .npz file.

The data vector is [−(A's nonzero values) (fixed CSC pattern), b (m), q (n)] (cvxpy writes A x + b ∈ K,
Clarabel A x + s = b); entry e of it is Σ coef[t] θ[col[t]] over its terms t in ptr[e]..ptr[e+1] (a CSR
matrix), summed from 0 in that order, which is how scipy's CSR product forms them, so the data are the
same floats as cvxpy's map gives.
P holds no Parameter here and is stored as it is.

The cache (load_or_build): one file per key in the user's cache folder ($TAXITEST_CACHE_DIR, else
$XDG_CACHE_HOME/taxitest, else ~/.cache/taxitest; subfolder conic-maps). The key is a SHA-256 of
everything that shapes the map: the problem's shape (every number the formulation reads, floats
exactly), the source text of the formulation and of this module, and the versions of cvxpy, scipy and
numpy, which compile it. A file is written to a temporary name beside its final one and renamed into
place (atomic: two runs writing at once leave one whole file, a reader never sees half of one); it
holds the key and a digest of its arrays, and a file whose key, digest or layout does not match
(stale, truncated, corrupt) is rebuilt from cvxpy and replaced, never used. A cache folder that cannot
be written only costs the rebuild. A writer killed before its rename leaves a temporary file, which the
next build of that map removes once it is STALE_TEMPORARY_S old.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from taxitest.disk_cache import read_cache_file, write_atomic

MAP_FORMAT = 1  # the file layout and the extraction below; part of every key
STALE_TEMPORARY_S = 600.0  # [s] a temporary file this old was left by a writer that was killed: removed
CONE_KINDS = ("zero", "nonneg", "soc")
_ARRAYS = ("p_data", "p_indices", "p_indptr", "a_indices", "a_indptr", "map_ptr", "map_col", "map_coef")


@dataclass(frozen=True)
class ConicMap:
    """Clarabel's data of a DPP problem as an affine function of the parameter vector.

    n variables, m rows; cones ((kind, dim), ...) in Clarabel's order, kind in CONE_KINDS; P (n × n, upper
    triangle, CSC arrays); A's CSC pattern (canonical: sorted rows, no duplicates); the data map (CSR over
    the a_nnz + m + n data entries, see the module docstring); params {name: (column, shape)} (Fortran
    order), param_size the length of θ without its trailing 1; variables {name: (column, size)} in the
    solution vector."""

    n: int
    m: int
    cones: tuple[tuple[str, int], ...]
    p_data: np.ndarray
    p_indices: np.ndarray
    p_indptr: np.ndarray
    a_indices: np.ndarray
    a_indptr: np.ndarray
    map_ptr: np.ndarray
    map_col: np.ndarray
    map_coef: np.ndarray
    params: dict
    param_size: int
    variables: dict

    @property
    def a_nnz(self) -> int:
        return len(self.a_indices)

    # ----------------------------------------------------------------- from cvxpy
    @staticmethod
    def from_problem(problem, params: dict, variables: dict) -> "ConicMap":
        """Read the map cvxpy compiled for a DPP problem; params and variables name its Parameters and
        Variables (every Parameter of the problem must be named)."""
        import cvxpy as cp
        import scipy.sparse as sp

        if not problem.is_dpp():
            raise ValueError("a ConicMap needs a DPP problem")
        for param in problem.parameters():  # any value: only the map's structure is compiled
            if param.value is None:
                param.value = np.zeros(param.shape)
        data, _, _ = problem.get_problem_data(cp.CLARABEL)
        prog = data[cp.settings.PARAM_PROB]
        names = {p.id: name for name, p in params.items()}
        missing = [pid for pid in prog.param_id_to_col if pid in prog.id_to_param and pid not in names]
        if missing:
            raise ValueError(f"the problem has Parameters without a name in params: ids {missing}")
        layout = {names[pid]: (int(col), tuple(prog.id_to_param[pid].shape))
                  for pid, col in prog.param_id_to_col.items() if pid in prog.id_to_param}
        constant_col = int(prog.total_param_size)
        prog.reduced_A.cache(keep_zeros=True)
        a_map = sp.csr_matrix(prog.reduced_A.reduced_mat)
        indices, indptr, shape = prog.reduced_A.problem_data_index
        n, m = int(shape[1]) - 1, int(shape[0])
        a_nnz = int(indptr[-2])  # the last column holds the offset b
        a = sp.csc_matrix((np.ones(a_nnz), np.asarray(indices[:a_nnz]), np.asarray(indptr[:-1])), shape=(m, n))
        if not a.has_canonical_format:  # the solver updates A by its nonzero values in this order
            raise ValueError("the conic A is not in canonical CSC form (sorted, no duplicates)")
        b_rows = np.asarray(indices[a_nnz:], dtype=np.int64)
        if len(np.unique(b_rows)) != len(b_rows):
            raise ValueError("the conic b has repeated rows")
        q_map = sp.csr_matrix(prog.q)
        P, _, _, _, _ = prog.apply_parameters(quad_obj=True)
        P = sp.triu(sp.csc_matrix(P)).tocsc()
        if prog.reduced_P.reduced_mat is not None and prog.reduced_P.reduced_mat.shape[1] > 1:
            if sp.csc_matrix(prog.reduced_P.reduced_mat)[:, :-1].nnz:
                raise ValueError("Parameters may enter the constraints and the linear cost only, not P")
        if not P.has_canonical_format:
            raise ValueError("P is not in canonical CSC form")
        # data entries: A values (cvxpy's, whose negation is Clarabel's A), then b by row, then q
        rows = [_csr_rows(a_map, range(a_nnz))]
        b_of_row = {int(r): a_nnz + i for i, r in enumerate(b_rows)}
        rows.append([_csr_row(a_map, b_of_row[r]) if r in b_of_row else ([], []) for r in range(m)])
        rows.append(_csr_rows(q_map, range(n)))
        ptr, cols, coefs = [0], [], []
        for group in rows:
            for c, v in group:
                cols.extend(c)
                coefs.extend(v)
                ptr.append(len(cols))
        cones = tuple(_cone(cone) for cone in _solver_cones(data["dims"]))
        var_layout = {name: (int(prog.var_id_to_col[v.id]), int(v.size)) for name, v in variables.items()}
        out = ConicMap(
            n=n, m=m, cones=cones,
            p_data=np.asarray(P.data, dtype=float), p_indices=np.asarray(P.indices, dtype=np.int64),
            p_indptr=np.asarray(P.indptr, dtype=np.int64),
            a_indices=np.asarray(a.indices, dtype=np.int64), a_indptr=np.asarray(a.indptr, dtype=np.int64),
            map_ptr=np.asarray(ptr, dtype=np.int64), map_col=np.asarray(cols, dtype=np.int64),
            map_coef=np.asarray(coefs, dtype=float), params=layout, param_size=constant_col, variables=var_layout,
        )
        out.check()
        return out

    # ----------------------------------------------------------------- checks, files
    def check(self) -> None:
        """Raise ValueError when the arrays do not fit together (a corrupt or foreign file)."""
        entries = self.a_nnz + self.m + self.n
        problems = []
        if any(kind not in CONE_KINDS or dim < 1 for kind, dim in self.cones) or sum(
                d for _, d in self.cones) != self.m:
            problems.append("cones")
        if len(self.a_indptr) != self.n + 1 or len(self.p_indptr) != self.n + 1 or len(self.p_data) != len(
                self.p_indices):
            problems.append("CSC pointers")
        if len(self.map_ptr) != entries + 1 or self.map_ptr[0] != 0 or self.map_ptr[-1] != len(self.map_col):
            problems.append("map pointers")
        if len(self.map_col) != len(self.map_coef) or np.any(np.diff(self.map_ptr) < 0):
            problems.append("map terms")
        if len(self.map_col) and (self.map_col.min() < 0 or self.map_col.max() > self.param_size):
            problems.append("map columns")
        for indptr, indices, rows in ((self.a_indptr, self.a_indices, self.m), (self.p_indptr, self.p_indices, self.n)):
            if indptr[0] != 0 or indptr[-1] != len(indices) or np.any(np.diff(indptr) < 0):
                problems.append("CSC pointers")
            elif len(indices) and (indices.min() < 0 or indices.max() >= rows):
                problems.append("CSC rows")
        for name, (col, shape) in self.params.items():
            if col < 0 or col + int(np.prod(shape, dtype=np.int64)) > self.param_size:
                problems.append(f"parameter {name}")
        for name, (col, size) in self.variables.items():
            if col < 0 or col + size > self.n:
                problems.append(f"variable {name}")
        if not (np.all(np.isfinite(self.map_coef)) and np.all(np.isfinite(self.p_data))):
            problems.append("values not finite")
        if problems:
            raise ValueError(f"inconsistent conic map: {', '.join(sorted(set(problems)))}")

    def header(self) -> dict:
        return {"n": self.n, "m": self.m, "cones": [list(c) for c in self.cones], "param_size": self.param_size,
                "params": {k: [c, list(s)] for k, (c, s) in self.params.items()},
                "variables": {k: [c, s] for k, (c, s) in self.variables.items()}}

    def digest(self) -> str:
        """SHA-256 of the header and every array (dtype, shape and bytes)."""
        h = hashlib.sha256(json.dumps(self.header(), sort_keys=True).encode())
        for name in _ARRAYS:
            a = np.ascontiguousarray(getattr(self, name))
            h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
            h.update(a.tobytes())
        return h.hexdigest()

    def same_as(self, other: "ConicMap") -> bool:
        """Exactly the same map (every array bitwise)."""
        return self.header() == other.header() and all(
            getattr(self, k).dtype == getattr(other, k).dtype and np.array_equal(getattr(self, k), getattr(other, k))
            for k in _ARRAYS)

    def save(self, path: Path, key: str) -> None:
        """Write to path atomically (disk_cache.write_atomic: a temporary file beside it, renamed into place)."""
        meta = json.dumps({"format": MAP_FORMAT, "key": key, "digest": self.digest(), **self.header()})
        buffer = io.BytesIO()
        np.savez(buffer, meta=np.frombuffer(meta.encode(), dtype=np.uint8),
                 **{name: getattr(self, name) for name in _ARRAYS})
        write_atomic(Path(path), buffer.getvalue())

    @staticmethod
    def load(path: Path, key: str) -> "ConicMap":
        """The map in path; ValueError (or OSError) when it is not a whole, consistent map for key."""
        with np.load(io.BytesIO(read_cache_file(Path(path))), allow_pickle=False) as z:
            meta = json.loads(z["meta"].tobytes().decode())
            if meta.get("format") != MAP_FORMAT or meta.get("key") != key:
                raise ValueError("a conic map file for another key or format")
            arrays = {name: z[name] for name in _ARRAYS}
        out = ConicMap(
            n=int(meta["n"]), m=int(meta["m"]), cones=tuple((str(k), int(d)) for k, d in meta["cones"]),
            params={k: (int(c), tuple(int(v) for v in s)) for k, (c, s) in meta["params"].items()},
            param_size=int(meta["param_size"]),
            variables={k: (int(c), int(s)) for k, (c, s) in meta["variables"].items()}, **arrays,
        )
        out.check()
        if out.digest() != meta.get("digest"):
            raise ValueError("a conic map file whose arrays do not match their digest")
        return out


def _csr_row(mat, i: int) -> tuple[list[int], list[float]]:
    lo, hi = mat.indptr[i], mat.indptr[i + 1]
    return mat.indices[lo:hi].tolist(), mat.data[lo:hi].tolist()


def _csr_rows(mat, rows) -> list[tuple[list[int], list[float]]]:
    return [_csr_row(mat, i) for i in rows]


def _solver_cones(dims):
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones

    return dims_to_solver_cones(dims)


def _cone(cone) -> tuple[str, int]:
    """(kind, dim) of a clarabel cone object."""
    import clarabel

    for kind, cls in (("zero", clarabel.ZeroConeT), ("nonneg", clarabel.NonnegativeConeT),
                      ("soc", clarabel.SecondOrderConeT)):
        if isinstance(cone, cls):
            return kind, int(cone.dim)
    raise ValueError(f"cone {cone!r} is not one of {CONE_KINDS}")


# --------------------------------------------------------------------- the on-disk cache
def cache_dir() -> Path:
    """Where compiled maps are kept: $TAXITEST_CACHE_DIR, else $XDG_CACHE_HOME/taxitest, else ~/.cache/taxitest;
    then conic-maps/."""
    explicit = os.environ.get("TAXITEST_CACHE_DIR")
    if explicit:
        return Path(explicit) / "conic-maps"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "taxitest" / "conic-maps"


def cache_key(material: dict, sources: tuple[Path, ...]) -> str | None:
    """SHA-256 over the problem's shape, the formulation's source files and the compiling packages' versions;
    None when a source cannot be read (then nothing is cached)."""
    from importlib.metadata import PackageNotFoundError, version

    h = hashlib.sha256()
    h.update(json.dumps({"map_format": MAP_FORMAT, "shape": material}, sort_keys=True).encode())
    try:
        for path in sources:
            h.update(hashlib.sha256(Path(path).read_bytes()).digest())
        for package in ("cvxpy", "scipy", "numpy"):
            h.update(f"{package}={version(package)};".encode())
    except (OSError, PackageNotFoundError):
        return None
    return h.hexdigest()


def load_or_build(material: dict, sources: tuple[Path, ...], build: Callable[[], ConicMap],
                  folder: Path | None = None) -> tuple[ConicMap, str]:
    """(the map, where it came from: "cache", "built" or "built, not cached (why)") for the shape."""
    key = cache_key(material, sources)
    if key is None:
        return build(), "built, not cached (a source or package version could not be read)"
    folder = cache_dir() if folder is None else Path(folder)
    path = folder / f"mpc-{key[:40]}.npz"
    try:
        return ConicMap.load(path, key), "cache"
    except Exception:  # noqa: BLE001 - missing, stale, truncated (BadZipFile), corrupt in any way: rebuild
        pass
    conic = build()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        conic.save(path, key)
    except OSError as exc:
        return conic, f"built, not cached ({exc.strerror or exc})"
    _remove_stale_temporaries(path)
    return conic, "built"


def _remove_stale_temporaries(path: Path) -> None:
    """Temporary files of this map left by writers killed before their rename (older than STALE_TEMPORARY_S, so
    a writer still at work keeps its own)."""
    import time

    now = time.time()
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        try:
            if now - tmp.stat().st_mtime > STALE_TEMPORARY_S:
                tmp.unlink()
        except OSError:
            pass
