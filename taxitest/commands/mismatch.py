"""`taxitest mismatch SCENARIO... --out DIR`: the model-mismatch study. Each scenario runs twice, on the
unicycle plant (the controller's own model) and on the JSBSim plant (the aircraft on its gear), with
everything else equal; the result is one overlay figure per scenario and a table of both plants.
Each scenario needs a name of its own (it names out/<name>/); Ctrl-C or SIGTERM stops the study and
writes the table of the runs so far (exit 1); an earlier study's table and figures are removed first.
"""

from __future__ import annotations

import sys
from pathlib import Path

from taxitest.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED, InputError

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
    from taxitest.commands.compare import table
    from taxitest.experiment import run_scenario
    from taxitest.plotting.run_plots import plot_comparison
    from taxitest.recorder import read_log
    from taxitest.results_folder import folder_name
    from taxitest.scenario import load_scenario

    worst = EXIT_OK
    rows = []
    seen: dict[str, str] = {}
    stopped = None
    for path in args.scenarios:
        runs = []
        for plant, overrides in PLANTS:
            try:
                scenario = load_scenario(path, list(args.overrides) + overrides)
                folder = folder_name(scenario.name)
                if seen.setdefault(folder, path) != path:
                    raise InputError(f"{path}: key name: {scenario.name!r} is also the name of {seen[folder]}; "
                                     f"expected a name of its own (each scenario gets out/<name>/)")
                if not runs:
                    (out / folder / "mismatch.png").unlink(missing_ok=True)
                result = run_scenario(scenario, out / folder / plant, plots=False)
            except InputError as exc:
                print(f"taxitest: error: {exc}", file=sys.stderr)
                worst = EXIT_BAD_INPUT
                break
            except KeyboardInterrupt as exc:  # while a run was built: stop the study
                stopped = str(exc) or "interrupted"
                break
            m = result.metrics
            rows.append((f"{scenario.name} / {plant}", m))
            runs.append((plant, result))
            print(f"{scenario.name} on {plant}: {result.outcome.status} at t = {result.outcome.stopped_at:.1f} s")
            if not result.ok and worst == EXIT_OK:
                worst = EXIT_RUN_FAILED
            if result.outcome.status == "interrupted":
                stopped = result.outcome.reason
                break
        if stopped is not None:
            print(f"taxitest: mismatch study stopped at {path}: {stopped}", file=sys.stderr)
            worst = max(worst, EXIT_RUN_FAILED)
            break
        if len(runs) == len(PLANTS) and all((r.out_dir / "log.csv").exists() for _, r in runs):
            parts = runs[0][1].parts
            logs = [(plant, read_log(r.out_dir / "log.csv")) for plant, r in runs]
            figure = plot_comparison(out / folder_name(scenario.name) / "mismatch.png", logs, parts.reference,
                                     parts.obstacles,
                                     parts.scenario.controller.w, parts.airport)
            print(f"  figure: {figure}")
    if rows:
        md = table(rows, markdown=True)
        (out / "mismatch.md").write_text(md + "\n")
        print(table(rows, markdown=False))
        print(f"table: {out / 'mismatch.md'}")
    return worst
