"""report.md of a sweep, and its plots: robustness against each parameter, a map over two parameters,
and the robustness CDF. Everything is drawn from the samples' records (summary.csv's rows)."""

from __future__ import annotations

import math
import shlex
from pathlib import Path

from taxitest.campaign.stats import clopper_pearson
from taxitest.campaign.store import NO_VERDICT

LEAST_ROBUST = 10
BINNED_MAP_MIN = 64  # from this many samples a map of continuous parameters shows binned failure fractions
PLOTS = {"parameters": "robustness_vs_parameters.png", "map": "map.png", "cdf": "robustness_cdf.png"}


def failure_definition(failure: str) -> str:
    if failure == "unsafe":
        return (
            "a sample fails when its robustness is negative at some plant step (a safety violation), or when it "
            "ended without a verdict of its own (crashed, hung, stopped early); missing the goal alone is not a "
            "failure"
        )
    return (
        "a sample fails when it is not a safe arrival at the goal, as `taxitest run` judges it (exit 1): a safety "
        "violation, a missed goal, or a run that crashed, hung or stopped early"
    )


def report_head(title: str, campaign) -> list[str]:
    """The first lines of a campaign's or a falsification's report: the title, the description, the base scenario
    with the campaign's fixed overrides."""
    lines = [f"# {title}", ""]
    if campaign.description:
        lines += [campaign.description, ""]
    fixed = f", with {', '.join(f'`{s}`' for s in campaign.fixed)}" if campaign.fixed else ""
    return lines + [f"- base scenario: `{campaign.scenario}`{fixed}"]


def write_report(
    out: Path, plan, records: list, *, shown_dir: str, executor: str = "", ran: int = 0, wall_s: float | None = None
) -> Path:
    """DIR/report.md and its plots; records in the plan's order (unfinished samples left out)."""
    campaign = plan.campaign
    keys = plan.keys
    n_planned = len(plan.samples)
    est = clopper_pearson(sum(r.failed for r in records), len(records))
    lines = report_head(f"Campaign {campaign.name}", campaign)
    lines += [
        f"- design: {_design(campaign, n_planned)}",
        f"- failure: {failure_definition(campaign.failure)}",
        f"- per-sample timeout: {plan.timeout_s:g} s",
        f"- samples: {len(records)} of {n_planned} finished"
        + (f"; {ran} run now, {len(records) - ran} from earlier runs (same resolved scenario)" if records else ""),
    ]
    if executor:
        lines.append(f"- executor: {executor}" + (f", {wall_s:.1f} s wall time" if wall_s is not None else ""))
    lines += ["", "| parameter | distribution |", "|---|---|"]
    lines += [f"| `{p.key}` | {_distribution(p)} |" for p in plan.parameters]

    lines += ["", "## Failure probability", "", f"**{est.text()}**", ""]
    unsafe = sum(r.unsafe and r.status not in NO_VERDICT for r in records)
    no_verdict = [r for r in records if r.status in NO_VERDICT]
    safe_arrivals = sum(r.status == "reached_goal" and not r.unsafe for r in records)
    missed = sum(r.status == "timeout" and not r.unsafe for r in records)
    lines += [
        f"- safety violated (robustness < 0): {unsafe}",
        f"- reached the goal safely: {safe_arrivals}",
        f"- stayed safe but missed the goal: {missed}",
        f"- no verdict of their own (crashed, hung, stopped early or refused; counted as failures): {len(no_verdict)}",
        "",
    ]
    for p in plan.parameters:
        if not p.discrete:
            continue
        lines += [
            f"### Per value of `{p.key}`",
            "",
            "| value | samples | failures | p | 95 % interval |",
            "|---|---|---|---|---|",
        ]
        for value in p.values:
            group = [r for r in records if r.params.get(p.key) == value]
            e = clopper_pearson(sum(r.failed for r in group), len(group))
            p_text = f"{e.p:.3g}" if e.n else "-"
            lines.append(f"| {_show(value)} | {e.n} | {e.failures} | {p_text} | [{e.low:.3g}, {e.high:.3g}] |")
        lines.append("")

    ranked = sorted((r for r in records if r.robustness_m is not None), key=lambda r: (r.robustness_m, r.sample))
    lines += [
        f"## The {min(LEAST_ROBUST, len(ranked))} least robust samples",
        "",
        "Robustness [m]: the least, over every plant step, of w − ‖p − p_ref(t)‖ and ‖p − o_i‖ − Δ_i; "
        "negative is a violation. Each reruns alone with the command beside it.",
        "",
        "| sample | " + " | ".join(f"`{k}`" for k in keys) + " | robustness [m] | status | failed | rerun |",
        "|---|" + "---|" * len(keys) + "---|---|---|---|",
    ]
    for r in ranked[:LEAST_ROBUST]:
        lines.append(
            f"| [{r.sample}](runs/{r.sample}/) | "
            + " | ".join(_show(r.params.get(k)) for k in keys)
            + f" | {r.robustness_m:.4g} | {r.status} | {'yes' if r.failed else 'no'} | "
            + f"`{rerun_command(shown_dir, r.sample)}` |"
        )
    if no_verdict:
        lines += ["", "## Samples without a verdict", "", "| sample | status | error |", "|---|---|---|"]
        lines += [
            f"| [{r.sample}](runs/{r.sample}/) | {r.status} | {r.error.replace('|', '/')[:200]} |"
            for r in no_verdict[:50]
        ]

    plots = plot_campaign(out, plan, records)
    lines += ["", "## Plots", ""]
    for kind, path in plots.items():
        lines += [f"![{kind}]({path.name})", ""]
    if "map" not in plots:
        lines += ["(no map: it needs two numeric parameters)", ""]
    path = Path(out) / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path


def rerun_command(shown_dir: str, sample: str) -> str:
    base = shown_dir.rstrip("/")
    scenario = shlex.quote(f"{base}/runs/{sample}/scenario.toml")
    return f"taxitest run {scenario} --out {shlex.quote(f'{base}/rerun/{sample}')}"


def plot_campaign(out: Path, plan, records: list) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    done = [r for r in records if r.robustness_m is not None]
    plots: dict[str, Path] = {}
    if not done:
        return plots
    plots["parameters"] = _against_parameters(plt, out / PLOTS["parameters"], plan, done)
    pair = plan.campaign.report_map or _map_pair(plan)
    if pair is not None:
        plots["map"] = _map(plt, out / PLOTS["map"], plan, records, pair)
    plots["cdf"] = _cdf(plt, out / PLOTS["cdf"], plan, done)
    return plots


def _against_parameters(plt, path, plan, done):
    n = len(plan.parameters)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    for ax, p in zip(axes.flat, plan.parameters):
        xs, labels = _positions(p, [r.params.get(p.key) for r in done])
        ys = [_clip(r.robustness_m) for r in done]
        failed = [r.failed for r in done]
        ax.scatter(
            [x for x, f in zip(xs, failed) if not f],
            [y for y, f in zip(ys, failed) if not f],
            s=18,
            c="tab:blue",
            label="passed",
        )
        ax.scatter(
            [x for x, f in zip(xs, failed) if f],
            [y for y, f in zip(ys, failed) if f],
            s=26,
            c="tab:red",
            marker="x",
            label="failed",
        )
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel(p.key)
        ax.set_ylabel("robustness [m]")
        if labels:
            ax.set_xticks(range(len(labels)), labels, rotation=30 if len(labels) > 4 else 0)
        if p.kind == "loguniform":
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"{plan.campaign.name}: robustness against each parameter (below 0: a violation)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _map(plt, path, plan, records, pair):
    """Cells of failure fraction when both parameters are discrete; otherwise each sample as a point
    coloured by its robustness, over the failure fraction in bins once there are enough samples."""
    import numpy as np
    from matplotlib.colors import SymLogNorm

    px, py = (plan.campaign.parameter(k) for k in pair)
    by = plan.campaign.report_map_by or _map_by(plan, pair)
    groups = (
        [(None, records)]
        if by is None
        else [(v, [r for r in records if r.params.get(by) == v]) for v in plan.campaign.parameter(by).values]
    )
    fig, axes = plt.subplots(1, len(groups), figsize=(5.4 * len(groups), 4.6), squeeze=False)
    cells = px.discrete and py.discrete
    finite = [abs(_clip(r.robustness_m)) for r in records if r.robustness_m is not None]
    scale = max(finite, default=1.0) or 1.0
    norm = SymLogNorm(linthresh=1.0, vmin=-scale, vmax=scale)
    shown = None
    for ax, (value, group) in zip(axes.flat, groups):
        if cells:
            fail = _cell_fraction(group, px, py)
            shown = ax.imshow(fail, origin="lower", cmap="Reds", vmin=0.0, vmax=1.0, aspect="auto")
            ax.set_xticks(
                range(len(px.values)), [_show(v) for v in px.values], rotation=45 if len(px.values) > 6 else 0
            )
            ax.set_yticks(range(len(py.values)), [_show(v) for v in py.values])
        else:
            xs, xlabels = _positions(px, [r.params.get(px.key) for r in group])
            ys, ylabels = _positions(py, [r.params.get(py.key) for r in group])
            if len(group) >= BINNED_MAP_MIN and not xlabels and not ylabels:
                counts, ex, ey = np.histogram2d(xs, ys, bins=8)
                fails, _, _ = np.histogram2d(xs, ys, bins=[ex, ey], weights=[float(r.failed) for r in group])
                frac = np.where(counts > 0, fails / np.maximum(counts, 1), np.nan).T
                ax.imshow(
                    frac,
                    origin="lower",
                    extent=(ex[0], ex[-1], ey[0], ey[-1]),
                    cmap="Greys",
                    vmin=0,
                    vmax=1,
                    alpha=0.35,
                    aspect="auto",
                )
            done = [(x, y, r) for x, y, r in zip(xs, ys, group) if r.robustness_m is not None]
            shown = ax.scatter(
                [d[0] for d in done],
                [d[1] for d in done],
                c=[_clip(d[2].robustness_m) for d in done],
                cmap="RdBu",
                norm=norm,
                s=30,
                edgecolors=["black" if d[2].failed else "none" for d in done],
            )
            lost = [(x, y) for x, y, r in zip(xs, ys, group) if r.robustness_m is None]
            if lost:
                ax.scatter(*zip(*lost), marker="x", c="black", label="no verdict")
                ax.legend(fontsize=8)
            if xlabels:
                ax.set_xticks(range(len(xlabels)), xlabels)
            if ylabels:
                ax.set_yticks(range(len(ylabels)), ylabels)
        ax.set_xlabel(px.key)
        ax.set_ylabel(py.key)
        ax.set_title(f"{by} = {_show(value)}" if by else plan.campaign.name, fontsize=10)
    label = (
        "failure fraction per cell"
        if cells
        else "robustness [m] (black edge: failed"
        + ("; grey bins: failure fraction)" if len(records) >= BINNED_MAP_MIN else ")")
    )
    fig.colorbar(shown, ax=list(axes.flat), label=label, shrink=0.9)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _cell_fraction(group, px, py):
    import numpy as np

    failures = np.zeros((len(py.values), len(px.values)))
    count = np.zeros_like(failures)
    for r in group:
        i, j = py.values.index(r.params.get(py.key)), px.values.index(r.params.get(px.key))
        failures[i, j] += r.failed
        count[i, j] += 1
    return np.where(count > 0, failures / np.maximum(count, 1), np.nan)


def _cdf(plt, path, plan, done):
    import numpy as np

    by = plan.campaign.report_map_by or next(
        (p.key for p in plan.parameters if p.discrete and len(p.values) <= 6), None
    )
    groups = [("all samples", done)]
    if by is not None:
        groups += [
            (f"{by} = {_show(v)}", [r for r in done if r.params.get(by) == v])
            for v in plan.campaign.parameter(by).values
        ]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, group in groups:
        if not group:
            continue
        values = np.sort([_clip(r.robustness_m) for r in group])
        ax.step(
            values,
            np.arange(1, len(values) + 1) / len(values),
            where="post",
            label=f"{label} ({len(values)})",
            lw=2.0 if label == "all samples" else 1.2,
        )
    ax.axvline(0.0, color="black", lw=0.8)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("robustness [m] (below 0: a violation)")
    ax.set_ylabel("fraction of samples ≤ x")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{plan.campaign.name}: robustness CDF (at 0: the probability of a violation)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _map_pair(plan):
    numeric = [p.key for p in plan.parameters if not p.discrete or all(_is_number(v) for v in p.values)]
    continuous = [p.key for p in plan.parameters if not p.discrete]
    keys = continuous + [k for k in numeric if k not in continuous]
    return (keys[0], keys[1]) if len(keys) >= 2 else None


def _map_by(plan, pair):
    return next((p.key for p in plan.parameters if p.discrete and p.key not in pair and len(p.values) <= 4), None)


def _positions(p, values):
    """x positions of values: the numbers themselves, or category indices with their labels."""
    if all(_is_number(v) for v in values):
        return values, None
    labels = [_show(v) for v in p.values] if p.discrete else sorted({_show(v) for v in values})
    return [labels.index(_show(v)) for v in values], labels


def _clip(value: float) -> float:
    """Robustness for plotting: −inf (a non-finite state) drawn at a large negative value."""
    return max(min(value, 1e9), -1e9)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _show(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _design(campaign, n: int) -> str:
    if campaign.method == "grid":
        return f"grid of every combination, {n} samples"
    names = {
        "random": "independent random draws",
        "lhs": "Latin hypercube (scipy.stats.qmc)",
        "sobol": "scrambled Sobol' sequence (scipy.stats.qmc)",
    }
    note = ""
    if campaign.method == "sobol" and n & (n - 1):
        note = f" ({n} is not a power of two, so the sequence's balance properties do not fully hold)"
    return f"{names[campaign.method]}, {n} samples, seed {campaign.seed}{note}"


def _distribution(p) -> str:
    if p.discrete:
        return f"{p.kind} {', '.join(_show(v) for v in p.values)}"
    if p.kind == "normal":
        bounds = "".join(f", {k} {v:g}" for k, v in (("min", p.low), ("max", p.high)) if v is not None)
        return f"normal μ {p.mu:g}, σ {p.sigma:g}{bounds}" + (" (rounded)" if p.integer else "")
    return f"{p.kind} [{p.low:g}, {p.high:g}]" + (" (rounded: an integer key)" if p.integer else "")
