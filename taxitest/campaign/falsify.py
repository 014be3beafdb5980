"""Falsification: search the campaign's continuous parameters for the least robust scenario.

The search space is the box of each continuous parameter (uniform and loguniform bounds, in log space for
loguniform; μ ± 3σ within min/max for a normal), scaled to [0, 1]; discrete parameters are drawn at
random for every evaluation. CMA-ES (pycma) minimises robustness [m] and is compared with random
search (uniform in the same box) at the same budget and seeds, by evaluations to the first violation
(robustness < 0), as ARCH-COMP's falsification category counts them. Every evaluation is a normal run
folder runs/<method>-s<seed>-<n>/, so a repeated call reuses what it already ran (same resolved scenario).
"""

from __future__ import annotations

import csv
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taxitest.campaign.executor import Executor
from taxitest.campaign.plan import Resolver
from taxitest.campaign.progress import CampaignProgress
from taxitest.campaign.store import NO_VERDICT, CampaignFolder, SampleRecord
from taxitest.campaign.worker import Job
from taxitest.errors import InputError

METHODS = ("cmaes", "random")
SIGMA0 = 0.3  # CMA-ES initial step in the unit box
MAX_CORNER_DIMENSION = 6  # above this the 2^d corners are too many to try first
NON_FINITE = "non_finite"  # a run's status when a state or barrier value was not finite: a violation
PENALTY = 1e6  # [m] objective of an evaluation without a robustness (crashed, hung): worse than any real run


@dataclass
class Evaluation:
    method: str
    seed: int
    index: int  # 1-based, in the order the method asked for its points
    generation: int
    record: SampleRecord

    @property
    def robustness(self) -> float | None:
        """[m]; −inf when a state or barrier value was not finite (metrics.json cannot hold −inf); None when
        the run ended without a verdict (crashed, hung)."""
        return robustness_of(self.record.status, self.record.robustness_m)

    @property
    def violation(self) -> bool:
        """Robustness below zero, or a state or barrier value that was not finite (itself a violation)."""
        return self.robustness is not None and self.robustness < 0


@dataclass
class Search:
    method: str
    seed: int
    evaluations: list[Evaluation]

    @property
    def first_violation(self) -> int | None:
        return next((e.index for e in self.evaluations if e.violation), None)

    @property
    def best(self) -> Evaluation | None:
        scored = [e for e in self.evaluations if e.robustness is not None]
        return min(scored, key=lambda e: (e.robustness, e.index)) if scored else None


class Space:
    """The unit box of the continuous parameters and how a point of it becomes parameter values."""

    def __init__(self, parameters):
        self.continuous = [p for p in parameters if not p.discrete]
        self.discrete = [p for p in parameters if p.discrete]
        if not self.continuous:
            raise InputError(
                "falsify needs at least one continuous parameter (uniform, normal or loguniform); "
                "the campaign has only choice/values"
            )
        self.boxes = [p.search_box() for p in self.continuous]

    @property
    def dimension(self) -> int:
        return len(self.continuous)

    def values(self, x, rng) -> dict:
        out = {}
        for p, (lo, hi), u in zip(self.continuous, self.boxes, x):
            u = min(max(float(u), 0.0), 1.0)
            if p.kind == "loguniform":
                value = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
            else:
                value = lo + u * (hi - lo)
            out[p.key] = p.typed(value)
        for p in self.discrete:
            out[p.key] = p.values[int(rng.integers(len(p.values)))]
        return out


def run_falsification(
    campaign,
    out: Path,
    *,
    budget: int,
    method: str = "cmaes",
    seeds=(None,),
    baseline: bool = True,
    popsize: int | None = None,
    stop_at_violation: bool = False,
    corners: bool = True,
    overrides=(),
    workers=None,
    scheduler=None,
    timeout_s: float | None = None,
    shown_dir: str | None = None,
    stream=None,
):
    """Returns (searches, counterexample record or None, confirmation dict or None)."""
    if method not in METHODS:
        raise InputError(f"--method {method!r}; expected one of {', '.join(METHODS)}")
    resolver = Resolver(campaign, overrides)
    longest = resolver.check_extremes()
    timeout = timeout_s or campaign.timeout_s or (120.0 + longest)
    space = Space(resolver.parameters)
    seeds = [campaign.seed if s is None else s for s in seeds]
    plans = [(method, s, False) for s in seeds]
    if baseline and method != "random":
        plans += [("random", s, True) for s in seeds]
    out = Path(out)
    folder = CampaignFolder(out)
    folder.lock()
    try:
        with _LazyExecutor(workers, scheduler) as executor:
            evaluate = _Evaluator(
                resolver,
                folder,
                executor,
                timeout,
                campaign.failure,
                stream,
                total=budget * len(plans),
                label=campaign.name,
            )
            try:
                searches = []
                for name, seed, is_baseline in plans:
                    stop = stop_at_violation or is_baseline
                    if name == "cmaes":
                        searches.append(_cmaes(space, evaluate, budget, seed, popsize, stop, corners))
                    else:
                        searches.append(_random(space, evaluate, budget, seed, popsize, stop))
            finally:
                evaluate.close()
        best = min(
            (e for s in searches for e in s.evaluations if e.robustness is not None),
            key=lambda e: (e.robustness, e.method, e.seed, e.index),
            default=None,
        )
        counterexample = confirmation = None
        if best is not None:
            counterexample = _write_counterexample(out, campaign, best)
            confirmation = _confirm(out, counterexample)
        _write_history(out / "history.csv", searches, [p.key for p in resolver.parameters])
        _plot_convergence(out / "convergence.png", campaign, searches)
        _write_report(
            out,
            campaign,
            space,
            searches,
            budget,
            best,
            confirmation,
            shown_dir or str(out),
            timeout,
            corners and corner_count(space.dimension) <= budget // 2,
        )
    finally:
        folder.close()
    return searches, best, confirmation


class _LazyExecutor:
    """Starts Dask only when an evaluation is not found in the folder already."""

    def __init__(self, workers, scheduler):
        self._args = (workers, scheduler)
        self._executor = None
        self.described = "nothing to run: every evaluation was finished before"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._executor is not None:
            self._executor.close()

    def run(self, jobs):
        if self._executor is None:
            self._executor = Executor(*self._args).__enter__()
            self.described = self._executor.describe()
        return self._executor.run(jobs)


class _Evaluator:
    def __init__(self, resolver, folder, executor, timeout, failure, stream, total, label):
        self.resolver, self.folder, self.executor = resolver, folder, executor
        self.timeout, self.failure = timeout, failure
        self.bar = CampaignProgress(total, label, stream)
        self.done = self.violations = 0

    def __call__(self, names: list[str], points: list[dict]) -> list[SampleRecord]:
        samples = [self.resolver.sample(n, p) for n, p in zip(names, points)]
        records = {}
        todo = []
        for s in samples:
            rec = self.folder.finished(s)
            if rec is not None and rec.status not in NO_VERDICT:
                records[s.name] = self.folder.rejudge(rec, self.failure)
            else:
                todo.append(s)
        by_name = {s.name: s for s in todo}
        if todo:
            jobs = [Job(s.name, s.data, s.source, self.timeout) for s in todo]
            for job, result in self.executor.run(jobs):
                records[job.name] = self.folder.write(by_name[job.name], result, self.failure)
        for s in samples:
            self.done += 1
            rec = records[s.name]
            r = robustness_of(rec.status, rec.robustness_m)
            self.violations += r is not None and r < 0
        self.bar.update(self.done, self.violations)
        return [records[s.name] for s in samples]

    def close(self):
        self.bar.close()


def robustness_of(status: str, robustness_m: float | None) -> float | None:
    return -math.inf if status == NON_FINITE else robustness_m


def _objective(rec: SampleRecord) -> float:
    r = robustness_of(rec.status, rec.robustness_m)
    if r is None or math.isnan(r):
        return PENALTY
    return min(max(r, -PENALTY), PENALTY)


def _cmaes(
    space: Space, evaluate, budget: int, seed: int, popsize, stop_at_violation: bool, corners: bool = True
) -> Search:
    """CMA-ES in the unit box. With corners, the box's 2^d corners come first (generation 0, as Breach's
    global Nelder-Mead starts), and CMA-ES starts from the best of them: extreme inputs are where
    violations of monotone effects lie, and a barrier that holds a margin at ~0 elsewhere makes a
    deceptive minimum that CMA-ES from the centre can settle in."""
    import cma

    rng = np.random.default_rng([seed, 1])  # the discrete parameters' draws
    # pycma cannot bound a 1-D search, so a 1-D space gets a second coordinate that nothing reads.
    d = max(2, space.dimension)
    options = {"bounds": [[0.0] * d, [1.0] * d], "seed": seed + 1, "verbose": -9}  # pycma: seed 0 = from the clock
    if popsize:
        options["popsize"] = popsize
    search = Search("cmaes", seed, [])
    x0 = np.full(d, 0.5)
    if corners and corner_count(space.dimension) <= budget // 2:
        points = [np.array(c, dtype=float) for c in itertools.product((0.0, 1.0), repeat=space.dimension)]
        records = _evaluate(search, evaluate, [space.values(x, rng) for x in points], 0)
        best = min(range(len(points)), key=lambda i: _objective(records[i]))
        x0[: space.dimension] = 0.5 + 0.8 * (points[best] - 0.5)  # just inside the best corner
        if stop_at_violation and search.first_violation is not None:
            return search
    generation = 0
    while len(search.evaluations) < budget:
        es = cma.CMAEvolutionStrategy(x0, SIGMA0, options)
        while len(search.evaluations) < budget and not es.stop():
            generation += 1
            xs = es.ask()
            take = xs[: budget - len(search.evaluations)]
            records = _evaluate(search, evaluate, [space.values(x, rng) for x in take], generation)
            if len(take) == len(xs):
                es.tell(xs, [_objective(r) for r in records])
            if stop_at_violation and search.first_violation is not None:
                return search
        x0 = rng.random(d)  # restart from a random point when CMA-ES has converged with budget left
    return search


def corner_count(dimension: int) -> int:
    return 2**dimension if dimension <= MAX_CORNER_DIMENSION else 2**62


def _random(space: Space, evaluate, budget: int, seed: int, popsize, stop_at_violation: bool) -> Search:
    rng = np.random.default_rng(seed)
    draws = np.random.default_rng([seed, 1])
    batch = popsize or (4 + int(3 * math.log(max(2, space.dimension))))  # CMA-ES's default population
    search = Search("random", seed, [])
    generation = 0
    while len(search.evaluations) < budget:
        generation += 1
        n = min(batch, budget - len(search.evaluations))
        _evaluate(search, evaluate, [space.values(rng.random(space.dimension), draws) for _ in range(n)], generation)
        if stop_at_violation and search.first_violation is not None:
            break
    return search


def _evaluate(search: Search, evaluate, points: list[dict], generation: int) -> list[SampleRecord]:
    start = len(search.evaluations)
    names = [f"{search.method}-s{search.seed}-{start + i + 1:04d}" for i in range(len(points))]
    records = evaluate(names, points)
    search.evaluations += [
        Evaluation(search.method, search.seed, start + i + 1, generation, r) for i, r in enumerate(records)
    ]
    return records


def _write_counterexample(out: Path, campaign, best: Evaluation) -> Path:
    from taxitest.scenario.toml_writer import dumps

    run_toml = out / "runs" / best.record.sample / "scenario.toml"
    data = tomllib.loads(run_toml.read_text())
    data["name"] = f"{campaign.name}-counterexample"
    what = ", ".join(f"{k} = {v!r}" for k, v in best.record.params.items())
    data["description"] = (
        f"least robust case found by taxitest falsify ({best.method}, seed {best.seed}, evaluation "
        f"{best.index}): {what}; robustness {best.robustness:.6g} m"
    )
    path = out / "counterexample.toml"
    path.write_text(dumps(data))
    return path


def _confirm(out: Path, path: Path) -> dict:
    """Run the counterexample alone, in this process, as `taxitest run` would."""
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    result = run_scenario(load_scenario(path), out / "counterexample", progress=False, plots=False)
    status = result.outcome.status
    return {
        "robustness_m": robustness_of(status, result.metrics.get("robustness_m")),
        "ok": result.ok,
        "status": status,
    }


def _write_history(path: Path, searches: list[Search], keys: list[str]) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(
            [
                "method",
                "seed",
                "evaluation",
                "generation",
                "sample",
                *keys,
                "robustness_m",
                "violation",
                "status",
                "best_robustness_m",
                "wall_s",
            ]
        )
        for s in searches:
            best = math.inf
            for e in s.evaluations:
                if e.robustness is not None:
                    best = min(best, e.robustness)
                writer.writerow(
                    [
                        s.method,
                        s.seed,
                        e.index,
                        e.generation,
                        e.record.sample,
                        *(_cell(e.record.params.get(k)) for k in keys),
                        _cell(e.robustness),
                        e.violation,
                        e.record.status,
                        _cell(best if math.isfinite(best) or best < 0 else None),
                        _cell(e.record.wall_s),
                    ]
                )


def _plot_convergence(path: Path, campaign, searches: list[Search]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    colours = {"cmaes": "tab:blue", "random": "tab:orange"}
    for s in searches:
        xs, ys, best = [], [], math.inf
        for e in s.evaluations:
            if e.robustness is not None:
                best = min(best, max(e.robustness, -1e9))
            if math.isfinite(best):
                xs.append(e.index)
                ys.append(best)
        label = f"{'CMA-ES' if s.method == 'cmaes' else 'random search'}, seed {s.seed}"
        ax.step(xs, ys, where="post", color=colours[s.method], alpha=0.9, label=label)
        if s.first_violation is not None:
            ax.plot([s.first_violation], [ys[xs.index(s.first_violation)]], "o", color=colours[s.method])
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("least robustness so far [m]")
    ax.set_title(f"{campaign.name}: falsification (dot: first violation)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write_report(out, campaign, space, searches, budget, best, confirmation, shown_dir, timeout, corners):
    from taxitest.campaign.report import report_head, rerun_command

    lines = report_head(f"Falsification: {campaign.name}", campaign)
    lines += [
        f"- budget: {budget} evaluations per search; per-evaluation timeout {timeout:g} s",
        "- objective: robustness [m], the least over every plant step of w − ‖p − p_ref(t)‖ and ‖p − o_i‖ − Δ_i; "
        "a violation is robustness < 0",
        "- search box (scaled to [0, 1]): "
        + "; ".join(
            f"`{p.key}` in [{lo:g}, {hi:g}]"
            + (" (log)" if p.kind == "loguniform" else "")
            + (" (rounded)" if p.integer else "")
            for p, (lo, hi) in zip(space.continuous, space.boxes)
        ),
    ]
    if space.discrete:
        lines.append("- drawn at random for each evaluation: " + ", ".join(f"`{p.key}`" for p in space.discrete))
    lines += [
        "",
        "## Evaluations to the first violation",
        "",
        "CMA-ES (pycma) against random search in the same box, same budget and seeds. Random search, as the "
        "baseline, stops at its first violation."
        + (
            f" CMA-ES first evaluates the box's {corner_count(space.dimension)} corners (generation 0 in history.csv) "
            "and starts from the best of them."
            if corners
            else " CMA-ES starts from the centre of the box."
        ),
        "",
        "| method | seed | evaluations | first violation at | least robustness [m] |",
        "|---|---|---|---|---|",
    ]
    for s in searches:
        b = s.best
        first = s.first_violation
        lines.append(
            f"| {'CMA-ES' if s.method == 'cmaes' else 'random search'} | {s.seed} | {len(s.evaluations)} | "
            f"{first if first is not None else f'none in {len(s.evaluations)}'} | "
            f"{f'{b.robustness:.4g}' if b else '-'} |"
        )
    for method in METHODS:
        runs = [s for s in searches if s.method == method]
        if len(runs) > 1:
            firsts = [s.first_violation for s in runs]
            found = sorted(f for f in firsts if f is not None)
            med = float(np.median([f if f is not None else math.inf for f in firsts]))
            lines.append("")
            lines.append(
                f"{method}: found a violation in {len(found)} of {len(runs)} seeds; median evaluations to the "
                f"first {med:g}"
                if math.isfinite(med)
                else f"{method}: median evaluations to the first violation "
                f"above the budget ({len(found)} of {len(runs)} seeds found one)"
            )
    lost = [e for s in searches for e in s.evaluations if e.record.status in NO_VERDICT]
    if lost:
        lines += [
            "",
            f"{len(lost)} evaluations ended without a verdict of their own (crashed, hung, stopped); they were "
            f"scored {PENALTY:g} m: " + ", ".join(f"{e.record.sample} ({e.record.status})" for e in lost[:10]),
        ]
    lines += ["", "## Counterexample", ""]
    if best is None:
        lines.append("No evaluation finished with a robustness.")
    else:
        verdict = "a violation" if best.robustness < 0 else "no violation: the least robust case found is still safe"
        lines += [
            f"The least robust case ({verdict}): {best.method}, seed {best.seed}, evaluation {best.index}, "
            f"robustness {best.robustness:.6g} m, with "
            + ", ".join(f"`{k}` = {v!r}" for k, v in best.record.params.items())
            + ".",
            "",
            f"`counterexample.toml` reruns it alone: `taxitest run {shown_dir.rstrip('/')}/counterexample.toml "
            f"--out {shown_dir.rstrip('/')}/counterexample`; its run folder is `runs/{best.record.sample}/` "
            f"(`{rerun_command(shown_dir, best.record.sample)}`).",
        ]
        if confirmation is not None:
            again = confirmation["robustness_m"]
            shown = "n/a" if again is None else f"{again:.6g}"
            lines += [
                "",
                f"Run alone here: robustness {shown} m, status {confirmation['status']}, "
                f"exit {'0' if confirmation['ok'] else '1'}"
                + (
                    " (the same result)" if again == best.robustness else f" (in the campaign: {best.robustness:.6g} m)"
                ),
            ]
    lines += ["", "![convergence](convergence.png)", ""]
    (Path(out) / "report.md").write_text("\n".join(lines))


def _cell(value):
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else value
