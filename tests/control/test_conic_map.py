"""The compiled MPC map kept on disk (taxitest.control.conic_map): the same data as cvxpy's own map for the
paper's problem shapes, and a cache that can only cost a rebuild, never hand back a wrong map."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from taxitest.control import conic_map
from taxitest.control.mpc_cbf import MAP_SOURCES, MpcCbf
from taxitest.dynamics import ModelParams
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference

REF = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
TWO_OBSTACLES = [Obstacle("a", (40.0, 6.0)), Obstacle("b", (70.0, -6.0))]
PAPER_MODEL = ModelParams(force_min=-3.0, force_max=3.0)  # the scenarios' unicycle (u_F in [-3, 3])
# the paper scenarios' problem shapes: N = 20 and 60, corridor only or with two obstacles, no rows,
# the discrete-time CBF of the runway scenario
SHAPES = {
    "n20_none": dict(horizon=20),
    "n20_two_obstacles": dict(horizon=20, obstacles=TWO_OBSTACLES),
    "n60_two_obstacles": dict(horizon=60, obstacles=TWO_OBSTACLES),
    "n20_no_ref_cbf": dict(horizon=20, reference_cbf=False),
    "n20_discrete": dict(horizon=20, discrete_cbf=True, obstacles=TWO_OBSTACLES[:1]),
    "n20_obstacle_slack_weight": dict(horizon=20, obstacles=TWO_OBSTACLES, obstacle_slack_weight=1e8),  # traffic
}


def _mpc(folder: Path, **kw) -> MpcCbf:
    kw = dict(kw)
    obstacles = kw.pop("obstacles", ())
    return MpcCbf(PAPER_MODEL, REF, obstacles, map_cache_dir=folder, **kw)


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def _cvxpy_data(mpc: MpcCbf):
    """cvxpy's own Clarabel data for the parameter values the controller's θ holds."""
    import cvxpy as cp

    problem, params, _ = mpc._cvxpy_problem()
    for name, param in params.items():
        param.value = mpc._qp.view(name).copy()
    data, _, _ = problem.get_problem_data(cp.CLARABEL)
    a = data["A"].tocsc()
    a.sort_indices()
    return sp.triu(data["P"]).tocsc(), data["c"], a, data["b"], data["dims"]


@pytest.mark.parametrize("name", SHAPES)
def test_the_cached_map_gives_cvxpys_data_bit_for_bit(name, tmp_path):
    built = _mpc(tmp_path, **SHAPES[name])
    cached = _mpc(tmp_path, **SHAPES[name])
    assert (built.map_source, cached.map_source) == ("built", "cache")
    assert cached._qp.conic.same_as(built._qp.conic)
    rng = np.random.default_rng(7)
    for _ in range(3):  # any parameter values: the map is affine in all of them
        cached._qp.theta[:-1] = rng.normal(scale=10.0, size=cached._qp.theta.size - 1)
        (pd, pi, pp), q, (a, ai, ap), b = cached._qp.data()
        P, c, A, bb, dims = _cvxpy_data(cached)
        for mine, theirs in ((pd, P.data), (pi, P.indices), (pp, P.indptr), (q, c), (a, A.data), (ai, A.indices),
                             (ap, A.indptr), (b, bb)):
            assert mine.shape == theirs.shape and np.array_equal(mine, theirs)
    cones = cached._qp.conic.cones
    assert [d for k, d in cones if k == "zero"] == [dims.zero]
    assert [d for k, d in cones if k == "nonneg"] == [dims.nonneg]
    assert [d for k, d in cones if k == "soc"] == list(dims.soc)


def test_a_step_from_the_cached_map_equals_one_from_cvxpys_solve(tmp_path):
    x = np.array([0.0, 1.0, 2.0, 0.1, 0.05, 0.0])
    u = {}
    for backend in ("direct", "direct", "cvxpy"):
        mpc = _mpc(tmp_path, horizon=20, obstacles=TWO_OBSTACLES, backend=backend, solver_options={})
        mpc.make_step(0.0, x)
        u[mpc.map_source], info = mpc.make_step(0.1, x)
        assert info.status == "optimal"
    np.testing.assert_allclose(u["cache"], u["cvxpy"], atol=1e-6)
    np.testing.assert_array_equal(u["cache"], u["built"])


def _map_file(folder: Path) -> Path:
    (path,) = [p for p in folder.iterdir() if p.suffix == ".npz"]
    return path


def _flip_one_array_byte(path: Path):
    import zipfile

    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    coef = bytearray(members["map_coef.npy"])
    coef[-3] ^= 0x40  # a coefficient's bits: a wrong map unless the digest catches it
    members["map_coef.npy"] = bytes(coef)
    with zipfile.ZipFile(path, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "one_coefficient", "another_key"])
def test_a_damaged_or_foreign_cache_file_is_rebuilt_never_used(damage, tmp_path):
    good = _mpc(tmp_path, horizon=5)._qp.conic
    path = _map_file(tmp_path)
    data = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not a map" * 100)
    elif damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "one_coefficient":
        _flip_one_array_byte(path)
    else:  # a whole, consistent map of another shape under this shape's name
        other = tmp_path.parent / f"{tmp_path.name}-other"
        _mpc(other, horizon=6)
        path.write_bytes(_map_file(other).read_bytes())
    again = _mpc(tmp_path, horizon=5)
    assert again.map_source == "built" and again._qp.conic.same_as(good)
    assert _mpc(tmp_path, horizon=5).map_source == "cache"  # and the file was replaced by a whole one
    assert _files(tmp_path) == [path.name]


def test_a_changed_shape_source_or_package_version_is_another_key(tmp_path, monkeypatch):
    base = _mpc(tmp_path, horizon=5).shape.key_material()
    heavier = _mpc(tmp_path, horizon=5, q_diag=(1e3, 1e3, 1e3, 1e3, 2e3, 1e3)).shape.key_material()
    assert conic_map.cache_key(base, MAP_SOURCES) != conic_map.cache_key(heavier, MAP_SOURCES)
    assert len(_files(tmp_path)) == 2
    edited = tmp_path / "mpc_problem.py"
    edited.write_bytes(MAP_SOURCES[0].read_bytes() + b"\n# edited\n")
    assert conic_map.cache_key(base, (edited, MAP_SOURCES[1])) != conic_map.cache_key(base, MAP_SOURCES)
    key = conic_map.cache_key(base, MAP_SOURCES)
    import importlib.metadata

    real = importlib.metadata.version
    monkeypatch.setattr(importlib.metadata, "version", lambda p: "0.0-other" if p == "cvxpy" else real(p))
    assert conic_map.cache_key(base, MAP_SOURCES) != key
    # a source that cannot be read (e.g. a zipped install): nothing is cached, the map is still built
    assert conic_map.cache_key(base, (tmp_path / "missing.py",)) is None


def test_a_float_that_is_not_finite_cannot_shape_a_key():
    shape = _mpc(None, horizon=3).shape
    with pytest.raises(ValueError, match="not finite"):
        type(shape)(**{**shape.__dict__, "max_speed": float("nan")}).key_material()


def test_an_unwritable_cache_folder_only_costs_the_rebuild(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    mpc = _mpc(blocker / "cache", horizon=5)  # mkdir fails (even for root): like a read-only home
    assert mpc.map_source.startswith("built, not cached (")
    assert mpc.make_step(0.0, np.zeros(6))[1].status == "optimal"
    # a home that cannot be written, found through the default location
    monkeypatch.delenv("TAXITEST_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(blocker))
    assert conic_map.cache_dir() == blocker / ".cache" / "taxitest" / "conic-maps"
    assert _mpc(None, horizon=5).map_source.startswith("built, not cached (")
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")  # not absolute: ignored, as the XDG spec says
    assert conic_map.cache_dir() == blocker / ".cache" / "taxitest" / "conic-maps"


def test_a_write_that_fails_midway_leaves_no_file_and_no_temporary(tmp_path, monkeypatch):
    def fail(*args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", fail)
    mpc = _mpc(tmp_path, horizon=5)
    assert mpc.map_source == "built, not cached (No space left on device)"
    assert _files(tmp_path) == []


def test_a_killed_writers_temporary_is_removed_by_the_next_build_once_stale(tmp_path):
    _mpc(tmp_path, horizon=5)
    path = _map_file(tmp_path)
    old, fresh = tmp_path / f".{path.name}.dead.tmp", tmp_path / f".{path.name}.busy.tmp"
    for tmp in (old, fresh):
        tmp.write_bytes(b"half a map")
    stale = path.stat().st_mtime - conic_map.STALE_TEMPORARY_S - 60.0
    os.utime(old, (stale, stale))
    path.unlink()  # the next run builds (and so tidies up)
    assert _mpc(tmp_path, horizon=5).map_source == "built"
    assert not old.exists() and fresh.exists()  # a writer still at work keeps its temporary


def test_two_processes_building_at_once_leave_one_whole_file(tmp_path):
    script = textwrap.dedent(f"""
        import sys
        from taxitest.control.mpc_cbf import MpcCbf
        from taxitest.dynamics import ModelParams
        from taxitest.reference import Reference
        ref = Reference.straight((0.0, 0.0), (100.0, 0.0), 3.0)
        sources = set()
        for _ in range(3):
            sources.add(MpcCbf(ModelParams(), ref, horizon=8, map_cache_dir={str(tmp_path)!r}).map_source)
        print(" ".join(sorted(sources)))
    """)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), results
    assert all(set(out.split()) <= {"built", "cache"} for out, _ in results), results
    assert len(_files(tmp_path)) == 1  # one whole file, no temporary left behind
    mpc = MpcCbf(ModelParams(), REF, horizon=8, map_cache_dir=tmp_path)
    assert mpc.map_source == "cache"
    assert mpc._qp.conic.same_as(MpcCbf(ModelParams(), REF, horizon=8, map_cache_dir=tmp_path / "fresh")._qp.conic)
