"""tools/same_outcomes.py, the before/after check of a refactoring: equal runs pass, a changed number, a changed
word or a missing run fails, and wall-clock timings are not compared."""

import importlib.util
import json
from pathlib import Path

TOOL = Path(__file__).resolve().parents[1] / "tools" / "same_outcomes.py"
spec = importlib.util.spec_from_file_location("same_outcomes", TOOL)
same_outcomes = importlib.util.module_from_spec(spec)
spec.loader.exec_module(same_outcomes)

METRICS = {"status": "reached_goal", "reached_goal": True, "min_h_ref": 30.5535987, "min_h_obs": None,
           "route_nodes": ["A", "B"], "solve_ms_median": 0.9, "wall_s": 7.9}
LOG = "t,x,u_F,solve_ms,status\n0,1.5,2.99999736,11.2,optimal\n0.1,1.6,2.5,0.8,optimal\n"


def batch(folder: Path, runs: dict) -> Path:
    for name, (metrics, log) in runs.items():
        (folder / name).mkdir(parents=True)
        (folder / name / "metrics.json").write_text(json.dumps(metrics))
        (folder / name / "log.csv").write_text(log)
    return folder


def test_equal_runs_are_the_same_whatever_their_timings(tmp_path, capsys):
    before = batch(tmp_path / "before", {"run": (METRICS, LOG)})
    after = batch(tmp_path / "after", {"run": ({**METRICS, "solve_ms_median": 5.0, "wall_s": 1.0},
                                                LOG.replace("11.2", "40.0"))})
    assert same_outcomes.main([str(before), str(after)]) == 0
    assert "1 of 1 runs the same" in capsys.readouterr().out


def test_a_difference_above_the_tolerance_a_changed_word_or_a_missing_run_fails(tmp_path):
    before = batch(tmp_path / "before", {"a": (METRICS, LOG), "b": (METRICS, LOG), "c": (METRICS, LOG)})
    after = batch(tmp_path / "after", {
        "a": ({**METRICS, "min_h_ref": 30.5535987 * (1 + 1e-8)}, LOG),
        "b": (METRICS, LOG.replace("optimal\n0.1", "infeasible\n0.1")),
    })
    rows = {r[0]: r for r in same_outcomes.compare(before, after, 1e-9)}
    assert rows["a"][1] > 1e-9 and rows["a"][2] == "min_h_ref" and not rows["a"][-1]
    assert rows["b"][3] == float("inf") and rows["b"][4] == "status@1" and not rows["b"][-1]
    assert rows["c"][2] == "missing" and not rows["c"][-1]
    assert same_outcomes.main([str(before), str(after)]) == 1
    rows = {r[0]: r for r in same_outcomes.compare(before, after, 1e-7)}
    assert rows["a"][-1]  # within a looser tolerance
