"""From a campaign to its samples: each one the base scenario with the parameters' values set, resolved
and checked by the scenario's own rules before any run starts.

A sample's identity is the hash of its resolved scenario (name and description left out): a folder whose
record carries the same hash holds a finished sample, whatever run produced it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

from taxitest.campaign.spec import Campaign, Parameter
from taxitest.errors import InputError
from taxitest.scenario.schema import (
    Scenario,
    apply_override,
    drop_replaced_options,
    load_scenario,
    parse_scenario,
    table_type,
)
from taxitest.scenario.toml_writer import dumps

MIN_TIMEOUT_S = 120.0  # [s] the per-sample limit is this plus the run's simulated duration (real time)


@dataclass(frozen=True)
class Sample:
    name: str  # its folder under runs/
    params: dict  # parameter key -> value, in the campaign's order
    data: dict  # the resolved scenario, TOML-ready
    digest: str  # hash of the resolved scenario without name and description
    source: str  # the base scenario file, for messages


@dataclass(frozen=True)
class Plan:
    campaign: Campaign
    base: Scenario
    parameters: tuple[Parameter, ...]  # the campaign's, typed against the scenario's keys
    samples: tuple[Sample, ...]
    timeout_s: float  # [s] per sample

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.parameters]


class Resolver:
    """Turns parameter values into checked samples of one base scenario."""

    def __init__(self, campaign: Campaign, overrides: list[str] = ()):
        self.campaign = campaign
        try:
            self.base = load_scenario(campaign.scenario, list(campaign.fixed) + list(overrides))
        except InputError as exc:
            raise InputError(f"{campaign.path}: key scenario: {exc}") from None
        self.base_data = _portable(copy.deepcopy(self.base.resolved))
        self.parameters = tuple(self._typed(p) for p in campaign.parameters)

    def _typed(self, p: Parameter) -> Parameter:
        found, current = _get(self.base_data, p.key)
        if not found or p.discrete:
            return p
        if isinstance(current, bool) or not isinstance(current, (int, float)):
            raise InputError(
                f'{self.campaign.path}: key parameters."{p.key}": {p.kind} draws numbers, but the scenario\'s '
                f"{p.key} is {current!r}; expected choice = [...] or values = [...]"
            )
        return dataclasses.replace(p, integer=isinstance(current, int))

    def sample(self, name: str, params: dict) -> Sample:
        """The base scenario with params set, parsed by the scenario's rules (InputError naming the key)."""
        data = copy.deepcopy(self.base_data)
        what = ", ".join(f"{k} = {_show(v)}" for k, v in params.items())
        for key, value in params.items():
            try:  # the --set path itself, so a key means here what it means on the command line
                apply_override(data, f"{key}={toml_value(value)}", str(self.campaign.scenario))
            except InputError as exc:
                raise InputError(f'{self.campaign.path}: key parameters."{key}": {exc}') from None
        for table in ("controller", "plant"):  # a parameter of the type: the base type's own options do not carry over
            given = {key.split(".")[1].split("[")[0] for key in params if key.startswith(table + ".")}
            drop_replaced_options(data, table, table_type(self.base_data, table), keep=given)
        data["name"] = f"{self.campaign.name}-{name}"
        data["description"] = f"campaign {self.campaign.name}, sample {name}: {what}"
        source = str(self.campaign.scenario)
        try:
            scenario = parse_scenario(data, source, base_dir=self.campaign.scenario.parent)
        except InputError as exc:
            keys = ", ".join(f'"{k}"' for k in params)
            raise InputError(
                f"{self.campaign.path}: key parameters.{keys if len(params) == 1 else '(' + keys + ')'}: "
                f"{what} is refused by the scenario: {exc}"
            ) from None
        resolved = _portable(scenario.resolved)
        return Sample(name, dict(params), resolved, scenario_digest(resolved), source)

    def check_extremes(self) -> float:
        """Build (airport, route, reference, obstacles) the base scenario and each parameter at each of its
        extreme values, so a value the scenario can only refuse once built (an obstacle past the end of the
        route, on the start) is caught before any run. Returns the longest run duration [s] seen."""
        from taxitest.scenario.build import build_parts

        longest = 0.0
        checks = [("base", {})] + [(p.key, {p.key: v}) for p in self.parameters for v in p.extremes()]
        for key, params in checks:
            sample = self.sample("check", params)
            scenario = parse_scenario(copy.deepcopy(sample.data), sample.source, base_dir=self.campaign.scenario.parent)
            try:
                parts = build_parts(scenario)
            except InputError as exc:
                where = "key scenario" if key == "base" else f'key parameters."{key}" = {_show(params[key])}'
                raise InputError(f"{self.campaign.path}: {where}: {exc}") from None
            longest = max(longest, parts.duration)
        return longest


def make_plan(campaign: Campaign, overrides: list[str] = (), check: bool = True) -> Plan:
    """Every sample of the campaign, resolved and checked; nothing runs."""
    resolver = Resolver(campaign, overrides)
    longest = resolver.check_extremes() if check else float(resolver.base.duration or 0.0)
    points = design(campaign, resolver.parameters)
    width = max(4, len(str(len(points) - 1)))
    samples = tuple(resolver.sample(f"{i:0{width}d}", params) for i, params in enumerate(points))
    timeout = campaign.timeout_s if campaign.timeout_s is not None else MIN_TIMEOUT_S + longest
    return Plan(campaign, resolver.base, resolver.parameters, samples, timeout)


def design(campaign: Campaign, parameters: tuple[Parameter, ...]) -> list[dict]:
    """The campaign's points as {key: value}: the grid's combinations in order, or n points of the unit
    cube (random, Latin hypercube, scrambled Sobol') mapped through each parameter's inverse CDF."""
    if campaign.method == "grid":
        return [
            dict(zip((p.key for p in parameters), combo))
            for combo in itertools.product(*(p.values for p in parameters))
        ]
    return [
        dict((p.key, p.from_unit(u)) for p, u in zip(parameters, row))
        for row in unit_points(campaign.method, campaign.samples, len(parameters), campaign.seed)
    ]


def unit_points(method: str, n: int, d: int, seed: int):
    """n points in [0, 1)^d; random draws row by row, so a longer campaign keeps the first n points."""
    import numpy as np
    from scipy.stats import qmc

    rng = np.random.default_rng(seed)
    if method == "random":
        return rng.random((n, d))
    if method == "lhs":
        return qmc.LatinHypercube(d, seed=rng).random(n)
    with warnings.catch_warnings():  # n not a power of two: the report says so
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d, scramble=True, seed=rng).random(n)


def toml_value(value) -> str:
    """A parameter value as TOML text, as one would write it after --set KEY= (exact for floats)."""
    return dumps({"v": value}).split("=", 1)[1].strip()


def scenario_digest(data: dict) -> str:
    """The identity of a resolved scenario: a hash of everything but its name and description."""
    body = {k: v for k, v in data.items() if k not in ("name", "description")}
    text = json.dumps(body, sort_keys=True, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _portable(data: dict) -> dict:
    """The resolved scenario with a relative aircraft path made absolute, so it runs from any folder."""
    aircraft = data.get("aircraft")
    if isinstance(aircraft, str) and aircraft.endswith(".toml") and Path(aircraft).is_file():
        data["aircraft"] = str(Path(aircraft).resolve())
    return data


def _get(data: dict, key: str):
    """(found, value) of a dotted key with list indices in a resolved scenario."""
    node = data
    for part in key.split("."):
        name, index = part[:-1].split("[", 1) if part.endswith("]") else (part, None)
        if not isinstance(node, dict) or name not in node:
            return False, None
        node = node[name]
        if index is not None:
            if not isinstance(node, list) or int(index) >= len(node):
                return False, None
            node = node[int(index)]
    return True, node


def _show(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else json.dumps(value) if isinstance(value, str) else str(value)
