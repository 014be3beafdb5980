"""The route cache (taxitest.routing.route_cache): a route read back equals the planner's bit for bit, a damaged
or foreign file is planned again and never used, and a warm run's start imports neither networkx nor pyproj."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from taxitest.airport import load_airport
from taxitest.errors import InputError
from taxitest.routing import Route, route_cache
from taxitest.routing.planner import plan_route

ROOT = Path(__file__).resolve().parents[2]
APRON = ROOT / "tests" / "fixtures" / "pushback_apron.geojson"
QUERIES = {  # (airport, start, goal, (radius, max turn, pushback radius), allowed runways)
    "klaf_paper": ("KLAF", "Purdue University Hangar 1", "RWY 28", (5.0, 135.0, None), set()),
    "klaf_cessna": ("KLAF", "Purdue University Hangar 1", "RWY 10", (12.0, 120.0, None), {"5/23"}),
    "pushback": (APRON, "Gate 1", "Gate 2", (25.0, 120.0, 22.0), set()),
    "nose_in": (APRON, "Gate 3", "Gate 2", (25.0, 120.0, None), set()),
    "towed": (APRON, "Gate 2", "Gate 3", (25.0, 120.0, None), set()),
}


def _airport(spec):
    return load_airport(str(spec))  # sets Airport.file (read_geojson alone does not)


def assert_same_route(a: Route, b: Route) -> None:
    """Every field equal, arrays bitwise with their dtype and shape, and of the same types."""
    for f in dataclasses.fields(Route):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "manoeuvres":
            assert len(x) == len(y)
            for m, n in zip(x, y):
                for g in dataclasses.fields(m):
                    _same(getattr(m, g.name), getattr(n, g.name), g.name)
        else:
            _same(x, y, f.name)


def _same(x, y, name: str) -> None:
    if isinstance(x, np.ndarray):
        assert isinstance(y, np.ndarray) and x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    else:
        assert type(x) is type(y) and x == y, (name, x, y)
        if isinstance(x, (list, tuple)):
            assert [type(v) for v in x] == [type(v) for v in y], name


@pytest.mark.parametrize("name", QUERIES)
def test_a_cached_route_equals_the_planned_one_bit_for_bit(name, tmp_path):
    spec, start, goal, limits, runways = QUERIES[name]
    airport = _airport(spec)
    fresh = plan_route(airport, start, goal, limits, allow_runways=runways)
    first, how = route_cache.cached_route(airport, start, goal, limits, runways, tmp_path)
    assert how == "planned"
    again, how = route_cache.cached_route(_airport(spec), start, goal, limits, runways, tmp_path)
    assert how == "cache"
    assert_same_route(fresh, first)
    assert_same_route(fresh, again)
    assert json.dumps(again.to_dict()) == json.dumps(fresh.to_dict())


def _route_file(folder: Path) -> Path:
    (path,) = folder.glob("route-*.json")
    return path


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "one_number", "another_key", "no_nodes",
                                    "corner_cut", "waypoint_moved", "node_moved"])
def test_a_damaged_or_foreign_route_file_is_planned_again_never_used(damage, tmp_path):
    spec, start, goal, limits, runways = QUERIES["klaf_paper"]
    airport = _airport(spec)
    good, _ = route_cache.cached_route(airport, start, goal, limits, runways, tmp_path)
    path = _route_file(tmp_path)
    text = path.read_text()
    doc = json.loads(text)
    if damage == "garbage":
        path.write_text("not a route" * 10)
    elif damage == "truncated":
        path.write_text(text[: len(text) // 2])
    elif damage == "empty":
        path.write_text("")
    elif damage == "one_number":  # the digest no longer matches
        doc["route"]["xy"][3][0] += 1e-9
        path.write_text(json.dumps(doc))
    elif damage == "another_key":  # a whole, consistent route of another query under this query's name
        other = tmp_path / "other"
        route_cache.cached_route(airport, start, "RWY 10", limits, runways, other)
        path.write_bytes(_route_file(other).read_bytes())
    else:  # a consistent digest (made again after the edit), but not a route of this airport
        r = doc["route"]
        if damage == "no_nodes":
            r["nodes"] = []
        elif damage == "corner_cut":  # every other node left out: straight across the grass
            keep = list(range(0, len(r["nodes"]) - 1, 2)) + [len(r["nodes"]) - 1]
            for name in ("nodes", "names", "xy"):
                r[name] = [r[name][i] for i in keep]
            r["taxi_span"], r["taxi_waypoints"] = [0, len(keep)], None
        elif damage == "waypoint_moved":  # what the reference follows, 30 m aside
            r["taxi_waypoints"][5][0] += 30.0
        else:  # a node and its position moved together
            r["xy"][5][0] += 30.0
            r["taxi_waypoints"][6][0] += 30.0
        doc["digest"] = route_cache._digest(r)
        path.write_text(json.dumps(doc))
    again, how = route_cache.cached_route(airport, start, goal, limits, runways, tmp_path)
    assert how == "planned"
    assert_same_route(good, again)
    assert route_cache.cached_route(airport, start, goal, limits, runways, tmp_path)[1] == "cache"  # replaced


def test_whatever_shapes_a_route_is_in_its_key(tmp_path, monkeypatch):
    spec, start, goal, limits, runways = QUERIES["klaf_paper"]
    airport = _airport(spec)
    key = route_cache.route_key(airport, start, goal, limits, runways)
    others = {
        route_cache.route_key(airport, start, "RWY 10", limits, runways),
        route_cache.route_key(airport, "Purdue University Hangar 2", goal, limits, runways),
        route_cache.route_key(airport, start, goal, (5.0 + 1e-12, 135.0, None), runways),
        route_cache.route_key(airport, start, goal, (5.0, 120.0, None), runways),
        route_cache.route_key(airport, start, goal, (5.0, 135.0, 4.0), runways),
        route_cache.route_key(airport, start, goal, limits, {"5/23"}),
    }
    copy = tmp_path / "KLAF.geojson"
    copy.write_bytes(Path(airport.file).read_bytes() + b" ")  # one byte more: another file
    others.add(route_cache.route_key(dataclasses.replace(airport, file=str(copy)), start, goal, limits, runways))
    real = route_cache.sources
    edited = tmp_path / "planner.py"
    edited.write_bytes(real()[0].read_bytes() + b"\n# edited\n")
    monkeypatch.setattr(route_cache, "sources", lambda: (edited, *real()[1:]))
    others.add(route_cache.route_key(airport, start, goal, limits, runways))
    monkeypatch.setattr(route_cache, "sources", real)
    from taxitest import disk_cache

    version = disk_cache.package_version
    monkeypatch.setattr(disk_cache, "package_version", lambda p: "0.0-other" if p == "networkx" else version(p))
    others.add(route_cache.route_key(airport, start, goal, limits, runways))
    assert key is not None and key not in others and len(others) == 9
    # an airport made in memory (no file) is not cached: planned every time
    assert route_cache.route_key(dataclasses.replace(airport, file=None), start, goal, limits, runways) is None


def test_a_failed_query_is_the_planners_error_and_is_not_cached(tmp_path):
    airport = _airport("KLAF")
    for goal in ("no such place", "Purdue University Hangar 1"):
        with pytest.raises(InputError) as planned:
            plan_route(airport, "Purdue University Hangar 1", goal, (5.0, 135.0, None))
        with pytest.raises(InputError) as cached:
            route_cache.cached_route(airport, "Purdue University Hangar 1", goal, (5.0, 135.0, None), set(), tmp_path)
        assert str(cached.value) == str(planned.value)
    assert not list(tmp_path.glob("*"))


def test_an_unwritable_cache_folder_only_costs_the_planning(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    spec, start, goal, limits, runways = QUERIES["klaf_paper"]
    route, how = route_cache.cached_route(_airport(spec), start, goal, limits, runways, blocker / "routes")
    assert how.startswith("planned, not cached (")
    assert_same_route(route, plan_route(_airport(spec), start, goal, limits))


def test_a_warm_start_imports_neither_networkx_nor_pyproj(tmp_path):
    """A run's parts built twice in fresh processes: the second reads its airport positions and route from the
    cache and never imports the graph or projection libraries (the first does)."""
    script = (
        "import sys\n"
        "from taxitest.scenario import load_scenario\n"
        "from taxitest.scenario.build import build_parts\n"
        f"parts = build_parts(load_scenario({str(ROOT / 'scenarios' / 'klaf_mpc_none.toml')!r}))\n"
        "print(parts.reference.length, sorted({'networkx', 'pyproj'} & set(sys.modules)))\n"
    )
    env = {**os.environ, "TAXITEST_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300)
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    (cold_length, cold), (warm_length, warm) = (r.stdout.split(" ", 1) for r in runs)
    assert cold.strip() == "['networkx', 'pyproj']" and warm.strip() == "[]"
    assert warm_length == cold_length
