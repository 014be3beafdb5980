"""`taxitest compare RESULT_DIR...`: overlay runs in one figure (like the paper's Figs. 3-5) and print a
metrics table. Runs are redrawn from their own results folders (scenario.toml, log.csv, metrics.json).
"""

from __future__ import annotations

import json
from pathlib import Path

from taxitest.errors import InputError

TABLE_COLUMNS = (
    ("run", None),
    ("plant", "plant"),
    ("controller", "controller"),
    ("goal", "reached_goal"),
    ("safe", "safe"),  # the verdict: both conditions at every plant step (metrics.is_safe)
    ("t goal [s]", "time_to_goal_s"),
    ("rms xtrack [m]", "rms_cross_track_m"),
    ("max xtrack [m]", "max_cross_track_m"),
    ("min h_ref", "min_h_ref"),
    ("min h_obs", "min_h_obs"),
    ("violation [s]", "time_in_violation_s"),
    ("infeasible", "infeasible_steps"),
    ("effort F", "control_effort_force"),
    ("effort τ", "control_effort_torque"),
    ("solve med [ms]", "solve_ms_median"),
)


def add_parser(sub):
    p = sub.add_parser("compare", help="overlay several results folders and print a metrics table")
    p.add_argument("results", nargs="+", help="results folders written by `taxitest run`")
    p.add_argument("--out", default="comparison.png", help="figure to write (default comparison.png)")
    p.add_argument("--labels", help="comma-separated labels, one per folder (default: folder names)")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.set_defaults(func=main)


def load_result(folder: Path) -> tuple[dict, dict, Path]:
    folder = Path(folder)
    for name in ("log.csv", "metrics.json", "scenario.toml"):
        if not (folder / name).exists():
            raise InputError(f"{folder}: not a results folder (no {name}); expected the --out folder of `taxitest run`")
    from taxitest.recorder import read_log

    try:
        metrics = json.loads((folder / "metrics.json").read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{folder / 'metrics.json'}: not valid JSON: {exc}") from None
    return read_log(folder / "log.csv"), metrics, folder / "scenario.toml"


def table(rows: list[tuple[str, dict]], markdown: bool, columns=TABLE_COLUMNS) -> str:
    """rows of (label, metrics) as a table of columns: (heading, metrics key) pairs, the first the label's."""
    header = [name for name, _ in columns]
    body = []
    for label, m in rows:
        cells = [label]
        for _, key in columns[1:]:
            v = m.get(key)
            if isinstance(v, bool):
                cells.append("yes" if v else "no")
            elif isinstance(v, float):
                cells.append(f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}")
            else:
                cells.append("-" if v is None else str(v))
        body.append(cells)
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in [header] + body) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join(fmt.format(*r) for r in [header] + body)


def _check_figure_path(path: str):
    """--out must name a figure format matplotlib writes (checked before any work is done)."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in formats:
        raise InputError(f"--out {path}: {('.' + suffix) if suffix else 'no extension'} is not a figure format; "
                         f"expected one of {', '.join('.' + f for f in sorted(formats))}")


def main(args) -> int:
    from taxitest.plotting.run_plots import plot_comparison
    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_parts

    _check_figure_path(args.out)
    folders = [Path(r) for r in args.results]
    labels = args.labels.split(",") if args.labels else [f.name for f in folders]
    if len(labels) != len(folders):
        raise InputError(f"--labels: {len(labels)} labels for {len(folders)} results folders; expected one each")
    loaded = [load_result(f) for f in folders]
    parts = build_parts(load_scenario(loaded[0][2]))
    runs = [(label, log) for label, (log, _, _) in zip(labels, loaded)]
    out = plot_comparison(Path(args.out), runs, parts.reference, parts.obstacles, parts.scenario.controller.w,
                          parts.airport)
    print(table([(label, m) for label, (_, m, _) in zip(labels, loaded)], args.markdown))
    print(f"figure: {out}")
    return 0
