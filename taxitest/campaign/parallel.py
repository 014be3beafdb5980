"""Scenario files run side by side on the campaign executor (`taxitest batch -j N`): each one's results folder
out/<name>/ is written as it ends, and the results come back in the order of the files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from taxitest.campaign.executor import Executor
from taxitest.campaign.worker import STATUS_BAD_INPUT, Job
from taxitest.errors import InputError
from taxitest.metrics import is_safe


@dataclass
class Ended:
    status: str
    stopped_at: float
    reason: str = ""


@dataclass
class ParallelRun:
    """What batch reads of a run (like experiment.RunResult), for a run made on a worker."""

    out_dir: Path
    outcome: Ended
    metrics: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        m = self.metrics
        return bool(m.get("reached_goal")) and bool(m.get("control_steps")) and is_safe(m)

    def verdict(self) -> str:
        if self.ok:
            return "ok"
        from taxitest.experiment import unsafe_text

        m, o = self.metrics, self.outcome
        why = []
        if not m.get("reached_goal"):
            reason = " ".join(o.reason.split())
            why.append(f"{o.status} at t = {o.stopped_at:.1f} s" + (f" ({reason})" if reason else ""))
        if not is_safe(m):
            why.append("unsafe: " + unsafe_text(m))
        return "FAILED: " + "; ".join(why)


def run_scenarios(
    loaded: list[tuple[str, object, str]],
    out: Path,
    workers: int,
    plots: bool | None,
    timeout_s: float = 7 * 24 * 3600.0,
) -> Iterator[tuple[object, ParallelRun | InputError]]:
    """loaded: (path, Scenario, folder name) with distinct folders. Yields (scenario, result or InputError)."""
    if not loaded:
        return
    jobs = [
        Job(folder, s.resolved, str(path), timeout_s, s.plots if plots is None else plots) for path, s, folder in loaded
    ]
    by_folder = {folder: s for _, s, folder in loaded}
    order = [folder for _, _, folder in loaded]
    ready: dict[str, object] = {}
    next_i = 0
    with Executor(workers=min(workers, len(jobs))) as executor:
        for job, result in executor.run(jobs):
            ready[job.name] = _store(Path(out) / job.name, result)
            while next_i < len(order) and order[next_i] in ready:
                yield by_folder[order[next_i]], ready.pop(order[next_i])
                next_i += 1


def _store(folder: Path, result: dict):
    from taxitest.results_folder import ResultsFolder

    if result["status"] == STATUS_BAD_INPUT:
        return InputError(result["error"])
    with ResultsFolder(folder) as claimed:
        claimed.clear()
        for name, data in result.get("files", {}).items():
            (folder / Path(name).name).write_bytes(data)
    metrics = result.get("metrics") or {}
    stopped = float(metrics.get("stopped_at_s") or 0.0)
    if result.get("metrics") is None:  # crashed, hung or lost: no metrics of its own
        metrics = {
            "status": result["status"],
            "reason": result["error"],
            "reached_goal": False,
            "control_steps": 0,
            "min_h_ref": None,
            "min_h_obs": None,
            "time_in_violation_s": 0.0,
        }
    return ParallelRun(folder, Ended(result["status"], stopped, result.get("error", "")), metrics)
