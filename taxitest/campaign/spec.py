"""Campaign files (TOML), read strictly like scenarios.

    name = "crosswind_mc"
    scenario = "../scenarios/klaf_mpc_crosswind.toml"   # relative to the campaign file
    method = "random"                                   # grid | random | lhs | sobol
    samples = 100                                       # not for grid: it runs every combination
    seed = 1
    set = ['route.to = "HS 05/23 A#24"']                # fixed overrides, written as for --set
    failure = "verdict"                                 # or "unsafe"
    timeout_s = 300                                     # per-sample wall-clock limit [s]

    [parameters."disturbance.force[0]"]                 # scenario keys as written for --set
    uniform = [-3.0, 0.0]                               # or values (grid), choice, normal, loguniform

    [report]
    map = ["disturbance.force[0]", "controller.horizon"]

A parameter has exactly one of `values = [...]` (grid axes), `choice = [...]`, `uniform = [lo, hi]`,
`normal = [mu, sigma]` (optional `min`, `max`: truncated) or `loguniform = [lo, hi]`. Every design draws
points in the unit cube and maps each coordinate through the parameter's inverse CDF, so random, LHS and
Sobol designs share one definition of each distribution. Whether a value is valid for the scenario is
the scenario's own business: see taxitest.campaign.plan.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from taxitest.errors import InputError
from taxitest.toml_input import Table, read_toml

METHODS = ("grid", "random", "lhs", "sobol")
FAILURES = ("verdict", "unsafe")
DISTRIBUTIONS = ("values", "choice", "uniform", "normal", "loguniform")
MAX_SAMPLES = 1_000_000
MAX_VALUES = 10_000


@dataclass(frozen=True)
class Parameter:
    """One scenario key and how it varies. low/high: uniform and loguniform bounds, or normal's optional
    min/max; integer: the scenario key takes integers, so drawn values are rounded."""

    key: str
    kind: str  # one of DISTRIBUTIONS
    values: tuple = ()
    low: float | None = None
    high: float | None = None
    mu: float | None = None
    sigma: float | None = None
    integer: bool = False  # set by the plan from the scenario key's type

    @property
    def discrete(self) -> bool:
        return self.kind in ("values", "choice")

    def from_unit(self, u: float):
        """The value at quantile u ∈ [0, 1) of this parameter's distribution."""
        u = min(max(float(u), 0.0), math.nextafter(1.0, 0.0))
        if self.discrete:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        if self.kind == "uniform":
            value = self.low + u * (self.high - self.low)
        elif self.kind == "loguniform":
            value = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            from scipy.stats import norm

            a = norm.cdf(self.low, self.mu, self.sigma) if self.low is not None else 0.0
            b = norm.cdf(self.high, self.mu, self.sigma) if self.high is not None else 1.0
            value = float(norm.ppf(a + u * (b - a), self.mu, self.sigma))
            value = min(
                max(value, self.low if self.low is not None else -math.inf),
                self.high if self.high is not None else math.inf,
            )
        return self.typed(value)

    def typed(self, value):
        """A drawn number as the scenario key wants it (rounded for integer keys)."""
        return int(round(value)) if self.integer else float(value)

    def search_box(self) -> tuple[float, float]:
        """The interval a falsifier searches: the bounds, or μ ± 3σ within min/max for a normal."""
        if self.kind == "normal":
            lo, hi = self.mu - 3 * self.sigma, self.mu + 3 * self.sigma
            return (
                max(lo, self.low) if self.low is not None else lo,
                min(hi, self.high) if self.high is not None else hi,
            )
        return (self.low, self.high)

    def extremes(self) -> list:
        """The values that bound what this parameter can take (all of them when discrete)."""
        if self.discrete:
            return list(self.values)
        return [self.typed(v) for v in (self.low, self.high) if v is not None]


@dataclass(frozen=True)
class Campaign:
    name: str
    description: str
    path: Path
    scenario: Path
    method: str
    samples: int | None  # None for grid
    seed: int
    fixed: tuple[str, ...]  # `key=value` overrides applied to the base scenario
    failure: str
    timeout_s: float | None  # None: from the scenario's duration (see plan.default_timeout)
    parameters: tuple[Parameter, ...]
    report_map: tuple[str, str] | None
    report_map_by: str | None

    def parameter(self, key: str) -> Parameter:
        return next(p for p in self.parameters if p.key == key)


def load_campaign(path: str | Path) -> Campaign:
    path = Path(path)
    source = str(path)
    top = Table(read_toml(path), source)
    name = top.take("name", str, path.stem)
    if not _is_name(name):
        top.fail("name", f"{name!r}; expected letters, digits, '_', '-' or '.' (it names every sample's scenario)")
    description = top.take("description", str, "")
    scenario_name = top.take("scenario", str)
    scenario = Path(os.path.normpath(path.parent / scenario_name))
    if not scenario.is_file():
        top.fail("scenario", f"{scenario_name!r}: no such file (relative to the campaign file, {scenario})")
    method = top.take("method", str, choices=METHODS)
    samples = top.take("samples", int, None, low=1, high=MAX_SAMPLES)
    seed = top.take("seed", int, 0, low=0, high=2**63 - 1)
    fixed = top.take("set", list, [])
    if not all(isinstance(item, str) and "=" in item for item in fixed):
        top.fail("set", f'expected a list of "key = value" strings as for --set, got {fixed!r}')
    failure = top.take("failure", str, "verdict", choices=FAILURES)
    timeout_s = top.take("timeout_s", float, None, low=1.0, high=7 * 24 * 3600.0)
    if timeout_s is not None and not math.isfinite(timeout_s):
        top.fail("timeout_s", f"{timeout_s!r}; expected a finite number of seconds")
    raw_params = top.take("parameters", dict)
    parameters = tuple(_parameter(key, value, source) for key, value in raw_params.items())
    if not parameters:
        top.fail("parameters", 'no parameters; expected at least one [parameters."key"] table')
    report = top.table("report")
    report_map = report.take("map", list, None)
    report_map_by = report.take("map_by", str, None)
    report.finish()
    top.finish()

    keys = [p.key for p in parameters]
    if report_map is not None:
        if len(report_map) != 2 or not all(k in keys for k in report_map) or report_map[0] == report_map[1]:
            raise InputError(
                f"{source}: key report.map: {report_map!r}; expected two different parameter keys of "
                f"this campaign ({', '.join(keys)})"
            )
        report_map = tuple(report_map)
    if report_map_by is not None and report_map_by not in keys:
        raise InputError(
            f"{source}: key report.map_by: {report_map_by!r} is not a parameter of this campaign; "
            f"expected one of {', '.join(keys)}"
        )
    if method == "grid":
        if samples is not None:
            top.fail(
                "samples",
                "a grid runs every combination of its values; expected no samples key "
                '(or method = "random", "lhs" or "sobol")',
            )
        for p in parameters:
            if p.kind != "values":
                raise InputError(
                    f'{source}: key parameters."{p.key}": a grid needs values = [...]; '
                    f"got {p.kind} (expected values, or a sampling method)"
                )
        count = math.prod(len(p.values) for p in parameters)
        if count > MAX_SAMPLES:
            raise InputError(
                f"{source}: key parameters: the grid has {count} combinations; expected at most {MAX_SAMPLES}"
            )
    else:
        if samples is None:
            top.fail("samples", f"missing; expected the number of samples for method = {method!r}")
        for p in parameters:
            if p.kind == "values":
                raise InputError(
                    f'{source}: key parameters."{p.key}": values = [...] are grid axes; '
                    f"expected choice = [...] with method = {method!r}"
                )
    return Campaign(
        name,
        description,
        path,
        scenario,
        method,
        samples,
        seed,
        tuple(fixed),
        failure,
        timeout_s,
        parameters,
        report_map,
        report_map_by,
    )


def _parameter(key: str, raw: dict, source: str) -> Parameter:
    where = f'parameters."{key}"'
    if not _is_key(key):
        raise InputError(
            f"{source}: key {where}: not a scenario key; expected dotted names as for --set, "
            f"e.g. controller.horizon, disturbance.force[0] or obstacles[0].offset"
        )
    t = Table(raw, source, where)
    given = [d for d in DISTRIBUTIONS if t.has(d)]
    if len(given) != 1:
        t.fail(
            given[1] if len(given) > 1 else "uniform",
            f"give exactly one of {', '.join(DISTRIBUTIONS)}; got {' and '.join(given) or 'none'}",
        )
    kind = given[0]
    if kind in ("values", "choice"):
        values = t.take(kind, list)
        if not 1 <= len(values) <= MAX_VALUES:
            t.fail(kind, f"expected 1 to {MAX_VALUES} values, got {len(values)}")
        for v in values:
            _check_finite(t, kind, v)
        t.finish()
        return Parameter(key, kind, values=tuple(values))
    pair = t.take(kind, list)
    if len(pair) != 2 or not all(_is_number(v) for v in pair):
        t.fail(kind, f"expected two numbers, got {pair!r}")
    a, b = (float(v) for v in pair)
    if not (math.isfinite(a) and math.isfinite(b)):
        t.fail(kind, f"{pair!r}; expected finite numbers")
    if kind == "normal":
        if not b > 0:
            t.fail(kind, f"sigma {b!r} must be positive; expected [mu, sigma] with sigma > 0")
        low, high = (t.take(k, float, None) for k in ("min", "max"))
        for k, v in (("min", low), ("max", high)):
            if v is not None and not math.isfinite(v):
                t.fail(k, f"{v!r}; expected a finite number")
        if low is not None and high is not None and not low < high:
            t.fail("max", f"{high!r} is not above min {low!r}")
        t.finish()
        return Parameter(key, kind, low=low, high=high, mu=a, sigma=b)
    if not a < b:
        t.fail(kind, f"{pair!r}; expected [lo, hi] with lo < hi")
    if kind == "loguniform" and not a > 0:
        t.fail(kind, f"{pair!r}; expected 0 < lo < hi")
    t.finish()
    return Parameter(key, kind, low=a, high=b)


def _is_key(key: str) -> bool:
    import re

    part = r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?"
    return re.fullmatch(rf"{part}(\.{part})*", key) is not None


def _is_name(name: str) -> bool:
    import re

    return re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}", name) is not None


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_finite(t: Table, name: str, value):
    if isinstance(value, float) and not math.isfinite(value):
        t.fail(name, f"{value!r}; expected finite numbers")
    if isinstance(value, list):
        for v in value:
            _check_finite(t, name, v)
