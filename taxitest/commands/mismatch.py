"""`taxitest mismatch SCENARIO... --out DIR`: the model-mismatch study. Each scenario runs twice, on the
unicycle plant (the controller's own model) and on the JSBSim plant (the aircraft on its gear), with
everything else equal; the result is one overlay figure per scenario and a table of both plants.
Each scenario needs a name of its own (it names out/<name>/); Ctrl-C or SIGTERM stops the study and
writes the table of the runs so far (exit 1); an earlier study's table and figures are removed first.
"""

from __future__ import annotations

from pathlib import Path

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED, InputError

PLANTS = (("unicycle", ["plant.type=\"unicycle\"", "plant.rate_hz=100.0"]),
          ("jsbsim", ["plant.type=\"jsbsim\"", "plant.rate_hz=120.0"]))


def add_parser(sub):
    p = sub.add_parser("mismatch", help="run scenarios on the unicycle and on the JSBSim plant and compare")
    p.add_argument("scenarios", nargs="+", help="scenario files (TOML); their plant section is replaced")
    p.add_argument("--out", default="results/mismatch", help="folder for the runs, figures and table")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override applied to every run (repeatable)")
    p.set_defaults(func=main)


def main(args) -> int:
    from taxitest.results_folder import ResultsFolder

    if not args.out.strip():
        raise InputError(f"--out {args.out!r}: is empty; expected a folder for the runs and the summary")
    with ResultsFolder(Path(args.out)) as claimed:  # the study's folder is its own while it runs
        claimed.clear(("mismatch.md",))  # an earlier study's table must not pass for this one's
        return _mismatch(args, claimed.path)


def _mismatch(args, out: Path) -> int:
    """The batch's loop (taxitest.commands.batch: load_each, run_each) over each scenario on each plant, then a
    figure per scenario from the logs its two runs kept and the table of every run."""
    from taxitest.commands.batch import load_each, run_each
    from taxitest.commands.compare import table
    from taxitest.plotting.run_plots import plot_comparison

    worst, loaded = load_each([(path, list(args.overrides) + overrides, plant)
                               for path in args.scenarios for plant, overrides in PLANTS])
    for _, _, folder in loaded:
        (out / folder).parent.joinpath("mismatch.png").unlink(missing_ok=True)
    rows, runs = [], {}

    def compared(scenario, result):
        plant = scenario.plant.kind
        rows.append((f"{scenario.name} / {plant}", result.metrics))
        runs.setdefault(scenario.name, []).append((plant, result))
        print(f"{scenario.name} on {plant}: {result.outcome.status} at t = {result.outcome.stopped_at:.1f} s")

    worst = max(worst, run_each(loaded, out, compared, what="mismatch study", plots=False))
    if any(not r.ok for pair in runs.values() for _, r in pair) and worst == EXIT_OK:
        worst = EXIT_RUN_FAILED
    for pair in runs.values():
        if len(pair) == len(PLANTS) and all(r.log for _, r in pair):
            parts = pair[0][1].parts
            figure = plot_comparison(pair[0][1].out_dir.parent / "mismatch.png", [(p, r.log) for p, r in pair],
                                     parts.reference, parts.obstacles, parts.scenario.controller.w, parts.airport)
            print(f"  figure: {figure}")
    if rows:
        md = table(rows, markdown=True)
        (out / "mismatch.md").write_text(md + "\n")
        print(table(rows, markdown=False))
        print(f"table: {out / 'mismatch.md'}")
    return worst
