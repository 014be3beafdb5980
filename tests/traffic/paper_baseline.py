"""The paper scenarios' metrics (without wall-time figures) as they were before traffic was wired into the
runner: the one-aircraft path must give them unchanged. Runs are made with the numeric kernels pinned
(tests/pinned_kernels.py), so the baseline holds on any x86-64 machine.

    python tests/traffic/paper_baseline.py --write    # regenerate paper_metrics.json (from a tree you trust)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BASELINE = Path(__file__).with_name("paper_metrics.json")
VOLATILE = ("wall_s", "real_time_factor", "solve_ms_median", "solve_ms_p95", "solve_ms_max",
            "provenance")  # provenance: the machine, commit and files of the run, not its outcome


def paper_scenarios() -> list[Path]:
    return sorted((ROOT / "scenarios").glob("*.toml"))


def metrics_of(path: Path, out_dir: Path) -> dict:
    """The run's metrics without the volatile ones, and its log's row count, in a pinned interpreter."""
    from pinned_kernels import call_pinned

    return call_pinned(__file__, "metrics_here", path, out_dir)


def metrics_here(path: Path, out_dir: Path) -> dict:
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    result = run_scenario(load_scenario(path), out_dir / path.stem, progress=False, plots=False)
    kept = {k: v for k, v in result.metrics.items() if k not in VOLATILE}
    kept["log_rows"] = (out_dir / path.stem / "log.csv").read_text().count("\n")
    return kept


def main(argv: list[str]) -> int:
    if argv != ["--write"]:
        print(__doc__)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data = {p.name: metrics_of(p, Path(tmp)) for p in paper_scenarios()}
    BASELINE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {BASELINE} ({len(data)} scenarios)")
    return 0


if __name__ == "__main__":
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    raise SystemExit(main(sys.argv[1:]))
