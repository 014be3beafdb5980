"""`taxitest sweep CAMPAIGN --out DIR`: run a campaign's samples on Dask and estimate its failure probability.

Every sample becomes a normal run folder DIR/runs/<sample>/ (it reruns alone with `taxitest run`), DIR/summary.csv
has one row per sample and DIR/report.md the failure probability, the least robust samples and plots.
Running the same command again runs only what is not finished. Exit codes: 0 no sample failed, 1 some
failed, 2 bad input (the campaign, a parameter value the scenario refuses, an unreachable scheduler).
"""

from __future__ import annotations

import sys
from pathlib import Path

from taxitest.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED


def add_parser(sub):
    p = sub.add_parser(
        "sweep", help="run a campaign (grid, random, LHS, Sobol) on Dask; failure probability and report"
    )
    add_campaign_arguments(p)
    p.add_argument("--plots", action="store_true", help="draw each sample's run plots too (slower)")
    p.add_argument("--retry", action="store_true", help="run again the samples that crashed, hung or were lost")
    p.add_argument("--dry-run", action="store_true", help="check the campaign and list its samples; run nothing")
    p.set_defaults(func=main)


def add_campaign_arguments(p):
    """The arguments sweep and falsify share."""
    p.add_argument("campaign", help="campaign file (TOML)")
    p.add_argument("--out", help="folder for the runs and the report (default results/campaigns/<campaign name>)")
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="worker processes of the local Dask cluster (default: one per core)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler instead, e.g. tcp://10.0.0.5:8786")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override applied to the base scenario of every sample (repeatable)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="per-sample wall-clock limit [s] (default: the campaign's timeout_s, else 120 s + the run's duration)",
    )


def main(args) -> int:
    from taxitest.campaign.plan import make_plan
    from taxitest.campaign.report import failure_definition
    from taxitest.campaign.spec import load_campaign
    from taxitest.campaign.store import NO_VERDICT
    from taxitest.campaign.sweep import run_sweep
    from taxitest.campaign.worker import STATUS_BAD_INPUT

    campaign = load_campaign(args.campaign)
    plan = make_plan(campaign, args.overrides)
    plan = _with_timeout(plan, args.timeout)
    if args.dry_run:
        print(
            f"{campaign.name}: {len(plan.samples)} samples of {campaign.scenario}, every one accepted by the scenario; "
            f"per-sample timeout {plan.timeout_s:g} s"
        )
        for s in plan.samples:
            print(f"  {s.name}  " + ", ".join(f"{k} = {v!r}" for k, v in s.params.items()))
        return EXIT_OK
    out = Path(args.out) if args.out else Path("results") / "campaigns" / campaign.name
    result = run_sweep(
        plan,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        plots=args.plots,
        retry=args.retry,
        shown_dir=str(out),
    )
    from taxitest.campaign.stats import clopper_pearson

    records = result.records
    est = clopper_pearson(sum(r.failed for r in records), len(records))
    print(
        f"{campaign.name}: {len(records)} samples, {result.ran} run now, {result.reused} finished before "
        f"({result.executor}; {result.wall_s:.1f} s)"
    )
    print(f"  failure probability {est.text()}")
    print(f"  (failure: {failure_definition(campaign.failure)})")
    ranked = sorted((r for r in records if r.robustness_m is not None), key=lambda r: r.robustness_m)
    if ranked:
        worst = ranked[0]
        print(f"  least robust: sample {worst.sample}, robustness {worst.robustness_m:.4g} m ({worst.status})")
    no_verdict = [r for r in records if r.status in NO_VERDICT]
    if no_verdict:
        print(
            f"  {len(no_verdict)} samples without a verdict of their own (crashed, hung, stopped): see the report",
            file=sys.stderr,
        )
    print(f"  results in {out}/ (summary.csv, report.md, runs/<sample>/)")
    refused = [r for r in records if r.status == STATUS_BAD_INPUT]
    if refused:
        print(
            f"taxitest: error: {len(refused)} samples were refused when built, e.g. {refused[0].sample}: "
            f"{refused[0].error}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    return EXIT_RUN_FAILED if any(r.failed for r in records) else EXIT_OK


def _with_timeout(plan, timeout):
    import dataclasses
    import math

    from taxitest.errors import InputError

    if timeout is None:
        return plan
    if not (math.isfinite(timeout) and timeout > 0):
        raise InputError(f"--timeout {timeout}: expected a positive number of seconds")
    return dataclasses.replace(plan, timeout_s=timeout)


def _positive_int(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}; expected at least 1")
    return value
