"""A sweep: every sample of a plan that its folder does not hold yet, on the executor, written as each
ends; then summary.csv and report.md over all of them."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from taxitest.campaign.executor import Executor, default_workers
from taxitest.campaign.plan import Plan
from taxitest.campaign.progress import CampaignProgress
from taxitest.campaign.report import write_report
from taxitest.campaign.store import NO_VERDICT, CampaignFolder, SampleRecord
from taxitest.campaign.worker import Job

SUMMARY_EVERY_S = 2.0  # [s] summary.csv is rewritten at most this often while samples end


@dataclass
class SweepResult:
    records: list[SampleRecord]  # finished samples, in the plan's order
    ran: int  # samples run by this call
    reused: int  # samples found finished in the folder
    executor: str
    wall_s: float
    summary: Path
    report: Path


def run_sweep(
    plan: Plan,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    plots: bool = False,
    retry: bool = False,
    shown_dir: str | None = None,
    stream=None,
) -> SweepResult:
    """retry: run again the samples recorded without a verdict of their own (crashed, hung, lost)."""
    out = Path(out)
    folder = CampaignFolder(out)
    folder.lock()
    try:
        return _sweep(plan, folder, workers, scheduler, plots, retry, shown_dir or str(out), stream)
    finally:
        folder.close()


def _sweep(plan, folder, workers, scheduler, plots, retry, shown_dir, stream) -> SweepResult:
    records: dict[str, SampleRecord] = {}
    todo, adopt = [], []
    by_digest = folder.records_by_digest()
    for sample in plan.samples:
        rec = folder.finished(sample)
        if rec is not None and not (retry and rec.status in NO_VERDICT):
            records[sample.name] = folder.rejudge(rec, plan.campaign.failure)
            continue
        found = by_digest.get(sample.digest)
        if found is not None and not (retry and found.status in NO_VERDICT):
            adopt.append((sample, found))
        else:
            todo.append(sample)
    for rec in folder.adopt(adopt):
        records[rec.sample] = folder.rejudge(rec, plan.campaign.failure)
    reused = len(records)
    (folder.root / "campaign.toml").write_text(plan.campaign.path.read_text())
    described = "nothing to run: every sample was finished before"
    started = time.perf_counter()
    ran = 0

    def ordered():
        return [records[s.name] for s in plan.samples if s.name in records]

    try:
        if todo:
            if not scheduler:  # no more local worker processes than samples to run
                workers = min(workers or default_workers(), len(todo))
            with Executor(workers, scheduler) as executor:
                described = executor.describe()
                by_name = {s.name: s for s in todo}
                jobs = [Job(s.name, s.data, s.source, plan.timeout_s, plots) for s in todo]
                bar = CampaignProgress(len(plan.samples), plan.campaign.name, stream)
                failed = sum(r.failed for r in records.values())
                bar.update(len(records), failed)
                last_summary = time.monotonic()
                try:
                    for job, result in executor.run(jobs):
                        if result["status"] == "interrupted":  # not finished: a rerun does it again
                            continue
                        rec = folder.write(by_name[job.name], result, plan.campaign.failure)
                        records[job.name] = rec
                        ran += 1
                        failed += rec.failed
                        bar.update(len(records), failed)
                        if time.monotonic() - last_summary > SUMMARY_EVERY_S:
                            folder.write_summary(ordered(), plan.keys)
                            last_summary = time.monotonic()
                finally:
                    bar.close()
    finally:
        wall = time.perf_counter() - started
        done = ordered()
        summary = folder.write_summary(done, plan.keys)
        report = write_report(
            folder.root, plan, done, shown_dir=shown_dir, executor=described, ran=ran, wall_s=wall if ran else None
        )
    return SweepResult(done, ran, reused, described, wall, summary, report)
