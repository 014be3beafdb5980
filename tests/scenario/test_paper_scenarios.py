"""The paper table's scenario files: every row states its expectation, and each variant in scenarios/paper/
differs from the base file it names only in the keys it marks (so the rows of one condition stay one problem)."""

import re
from pathlib import Path

import pytest

from taxitest.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
VARIANTS = sorted((SCENARIOS / "paper").glob("*.toml"))
VARIANT_KEYS = {("controller", "horizon"), ("controller", "solver"), ("controller", "sqp_iterations")}


def _flat(d: dict, prefix=()):
    for key, value in d.items():
        if isinstance(value, dict):
            yield from _flat(value, prefix + (key,))
        else:
            yield prefix + (key,), value


def test_there_are_variants_for_every_solver_and_horizon():
    names = {p.stem for p in VARIANTS}
    for base in ("klaf_mpc_crosswind_no_observer", "klaf_mpc_crosswind_obstacles_no_observer"):
        for suffix in ("sqp", "ipopt", "n60", "n60_sqp", "n60_ipopt"):
            assert f"{base}_{suffix}" in names


@pytest.mark.parametrize("path", list(SCENARIOS.glob("klaf_*.toml")) + list(SCENARIOS.glob("runway_*.toml")) + VARIANTS,
                         ids=lambda p: p.stem)
def test_every_paper_row_states_its_expectation(path):
    assert re.search(r'^expect = "(safe|unsafe|no_goal)"', path.read_text(), flags=re.M), path


@pytest.mark.parametrize("path", VARIANTS, ids=lambda p: p.stem)
def test_variant_differs_from_its_base_only_in_the_marked_keys(path):
    text = path.read_text()
    base_name = re.match(r"# Variant of \.\./(\S+\.toml)", text).group(1)
    variant, base = load_scenario(path), load_scenario(SCENARIOS / base_name)
    v, b = dict(_flat(variant.resolved)), dict(_flat(base.resolved))
    differ = {k for k in v.keys() | b.keys() if v.get(k) != b.get(k)} - {("name",), ("description",), ("expect",)}
    assert differ <= VARIANT_KEYS and differ, differ
    assert variant.name == path.stem and variant.name.startswith(base.name + "_")
    marked = {line.split("=")[0].strip() for line in text.splitlines() if "(variant)" in line and "=" in line}
    assert marked == {k[1] for k in differ}
