"""`taxitest falsify CAMPAIGN --budget N --out DIR`: search a campaign's continuous parameters for the least
robust scenario (CMA-ES or random search, evaluated in parallel on Dask) and write counterexample.toml.

Writes DIR/history.csv (every evaluation), DIR/convergence.png, DIR/counterexample.toml (the least robust
scenario; it runs alone with `taxitest run`) and DIR/report.md, which compares evaluations to the first
violation with random search at the same budget and seeds. Exit codes: 0 no violation found, 1 a
violation found (the counterexample fails), 2 bad input.
"""

from __future__ import annotations

from pathlib import Path

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED, InputError

MAX_BUDGET = 100_000


def add_parser(sub):
    from taxitest.commands.sweep import add_campaign_arguments

    p = sub.add_parser("falsify", help="search a campaign's parameters for a violation (CMA-ES or random search)")
    add_campaign_arguments(p)
    p.add_argument("--budget", type=int, required=True, metavar="N", help="evaluations per search")
    p.add_argument("--method", choices=("cmaes", "random"), default="cmaes", help="the optimiser (default cmaes)")
    p.add_argument(
        "--seeds",
        default=None,
        metavar="S[,S...]",
        help="seeds to search with, each a search of its own (default: the campaign's seed)",
    )
    p.add_argument(
        "--popsize",
        type=int,
        default=None,
        metavar="K",
        help="points per generation, evaluated in parallel (default: CMA-ES's 4 + 3 ln d)",
    )
    p.add_argument("--no-baseline", action="store_true", help="skip the random-search comparison")
    p.add_argument(
        "--no-corners",
        action="store_true",
        help="start CMA-ES from the centre instead of trying the box's 2^d corners first",
    )
    p.add_argument("--stop-at-violation", action="store_true", help="stop each search at its first violation")
    p.set_defaults(func=main)


def main(args) -> int:
    from taxitest.campaign.falsify import run_falsification
    from taxitest.campaign.spec import load_campaign

    if not 1 <= args.budget <= MAX_BUDGET:
        raise InputError(f"--budget {args.budget}: expected 1 to {MAX_BUDGET} evaluations")
    if args.popsize is not None and not 2 <= args.popsize <= 1000:
        raise InputError(f"--popsize {args.popsize}: expected 2 to 1000")
    if args.timeout is not None and not (args.timeout > 0 and args.timeout < float("inf")):
        raise InputError(f"--timeout {args.timeout}: expected a positive number of seconds")
    seeds = _seeds(args.seeds)
    campaign = load_campaign(args.campaign)
    out = Path(args.out) if args.out else Path("results") / "falsify" / campaign.name
    searches, best, confirmation = run_falsification(
        campaign,
        out,
        budget=args.budget,
        method=args.method,
        seeds=seeds,
        baseline=not args.no_baseline,
        popsize=args.popsize,
        stop_at_violation=args.stop_at_violation,
        corners=not args.no_corners,
        overrides=args.overrides,
        workers=args.workers,
        scheduler=args.scheduler,
        timeout_s=args.timeout,
        shown_dir=str(out),
    )
    for s in searches:
        first = s.first_violation
        b = s.best
        print(
            f"{campaign.name}: {s.method} seed {s.seed}: {len(s.evaluations)} evaluations, "
            + (f"first violation at evaluation {first}" if first is not None else "no violation")
            + (f", least robustness {b.robustness:.4g} m" if b else "")
        )
    if best is not None:
        print(
            f"  counterexample: {out}/counterexample.toml (robustness {best.robustness:.4g} m; run alone: "
            f"{_m(confirmation['robustness_m'])} m, {confirmation['status']})"
        )
    print(f"  results in {out}/ (history.csv, convergence.png, report.md, runs/)")
    return EXIT_RUN_FAILED if best is not None and best.robustness < 0 else EXIT_OK


def _seeds(text: str | None):
    if text is None:
        return [None]
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise InputError(f"--seeds {text!r}: expected whole numbers separated by commas, e.g. 0,1,2") from None
    if not seeds or len(seeds) > 100 or any(s < 0 or s > 2**31 for s in seeds):
        raise InputError(f"--seeds {text!r}: expected 1 to 100 seeds from 0 to 2^31")
    return seeds


def _m(value) -> str:
    return "n/a" if value is None else f"{value:.4g}"
