"""A campaign's folder: runs/<sample>/ as each sample ends, their records, summary.csv, and a lock.

    DIR/runs/<sample>/   scenario.toml, log.csv, metrics.json (error.txt): a normal run folder, plus
                         sample.json, the sample's record (its hash, values, status and verdict)
    DIR/summary.csv      one row per sample of the plan
    DIR/.lock            held while a campaign writes here; a second one into the same folder is refused

A sample's folder appears whole or not at all (written beside it, then renamed), so an interrupted
campaign leaves only finished samples, which a rerun skips when their hash matches.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from taxitest.campaign.worker import STATUS_BAD_INPUT, STATUS_CRASHED, STATUS_ERROR, STATUS_HUNG, STATUS_LOST
from taxitest.errors import InputError
from taxitest.metrics import is_safe

RECORD = "sample.json"
# The run did not end by itself with a verdict of its own: its safety is unknown, so it counts as a failure.
NO_VERDICT = (
    STATUS_HUNG,
    STATUS_CRASHED,
    STATUS_BAD_INPUT,
    STATUS_ERROR,
    STATUS_LOST,
    "plant_stopped",
    "interrupted",
    "io_error",
)
SUMMARY_TAIL = (
    "status",
    "failed",
    "unsafe",
    "reached_goal",
    "min_h_ref",
    "min_h_obs",
    "violation_s",
    "robustness_m",
    "wall_s",
    "error",
)


@dataclass
class SampleRecord:
    sample: str
    digest: str
    params: dict
    status: str
    failed: bool
    unsafe: bool  # robustness < 0 at some plant step, or not known to be safe
    reached_goal: bool
    min_h_ref: float | None
    min_h_obs: float | None
    violation_s: float | None
    robustness_m: float | None  # [m] least safety margin; negative is a violation
    wall_s: float | None  # [s] the sample on its worker, from fork to result
    error: str = ""

    def row(self, keys: list[str]) -> dict:
        out = {"sample": self.sample}
        out.update({k: _cell(self.params.get(k)) for k in keys})
        out.update({k: _cell(getattr(self, k)) for k in SUMMARY_TAIL})
        return out


def judge(status: str, metrics: dict | None, failure: str) -> tuple[bool, bool]:
    """(failed, unsafe) of a finished sample. failure = "verdict": every run that is not a safe arrival at
    the goal fails (the exit code of `taxitest run`); "unsafe": only a safety violation fails. Either way a
    run without a verdict of its own (crashed, hung, stopped) fails, and so does one that logged nothing."""
    if not metrics or not metrics.get("control_steps"):
        return True, True
    robustness = metrics.get("robustness_m")
    safe = robustness is not None and robustness >= 0 and is_safe(metrics)
    if status in NO_VERDICT:
        return True, not safe
    if failure == "unsafe":
        return not safe, not safe
    return not (status == "reached_goal" and bool(metrics.get("reached_goal")) and safe), not safe


def make_record(sample, result: dict, failure: str) -> SampleRecord:
    m = result.get("metrics") or {}
    failed, unsafe = judge(result["status"], result.get("metrics"), failure)
    return SampleRecord(
        sample=sample.name,
        digest=sample.digest,
        params=dict(sample.params),
        status=result["status"],
        failed=failed,
        unsafe=unsafe,
        reached_goal=bool(m.get("reached_goal", False)),
        min_h_ref=m.get("min_h_ref"),
        min_h_obs=m.get("min_h_obs"),
        violation_s=violation_time(m),
        robustness_m=m.get("robustness_m"),
        wall_s=result.get("wall_s"),
        error=" ".join(str(result.get("error") or "").split()),
    )


def violation_time(metrics: dict) -> float | None:
    """[s] the run's time in violation: its own aircraft's and, for a traffic run, every other aircraft's and
    every pair's closer than Δ (metrics.json's time_in_violation_s is the ego aircraft's alone there)."""
    own = metrics.get("time_in_violation_s")
    if own is None:
        return None
    parts = [own]
    parts += [a.get("time_in_violation_s") for a in (metrics.get("traffic") or {}).values()]
    parts += [pair.get("violation_s") for pair in (metrics.get("separation") or {}).values()]
    if any(v is None for v in parts):
        return None
    return float(sum(parts))


class CampaignFolder:
    def __init__(self, root: Path):
        self.root = Path(root)
        self.runs = self.root / "runs"
        self._lock = None

    def lock(self) -> None:
        """Hold DIR/.lock until close(); InputError when another campaign holds it."""
        import fcntl

        self.runs.mkdir(parents=True, exist_ok=True)
        fh = open(self.root / ".lock", "a+")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise InputError(
                f"{self.root}: another campaign is writing into this folder; expected a folder of its "
                f"own, or wait until it ends"
            ) from None
        self._lock = fh
        for stale in list(self.runs.glob(".*.partial-*")) + list(self.runs.glob(".*.old-*")):
            shutil.rmtree(stale, ignore_errors=True)  # left by a campaign killed while writing a sample

    def close(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def record(self, name: str) -> SampleRecord | None:
        path = self.runs / name / RECORD
        try:
            return SampleRecord(**json.loads(path.read_text()))
        except (OSError, ValueError, TypeError):
            return None

    def finished(self, sample) -> SampleRecord | None:
        """The sample's record when its folder holds this very scenario (same hash), else None."""
        rec = self.record(sample.name)
        return rec if rec is not None and rec.digest == sample.digest else None

    def rejudge(self, rec: SampleRecord, failure: str) -> SampleRecord:
        """The record judged for this campaign's failure definition (a finished sample may come from a campaign
        that judged it otherwise), from the run's own metrics.json."""
        try:
            metrics = json.loads((self.runs / rec.sample / "metrics.json").read_text())
        except (OSError, ValueError):
            metrics = None
        failed, unsafe = judge(rec.status, metrics, failure)
        if (failed, unsafe) != (rec.failed, rec.unsafe):
            rec = SampleRecord(**{**asdict(rec), "failed": failed, "unsafe": unsafe})
            (self.runs / rec.sample / RECORD).write_text(json.dumps(asdict(rec), indent=1) + "\n")
        return rec

    def records_by_digest(self) -> dict[str, SampleRecord]:
        """Every finished sample in the folder, by the hash of its scenario."""
        found: dict[str, SampleRecord] = {}
        for path in sorted(self.runs.glob("*/" + RECORD)):
            rec = self.record(path.parent.name)
            if rec is not None and rec.sample == path.parent.name:
                found.setdefault(rec.digest, rec)
        return found

    def adopt(self, pairs: list) -> list[SampleRecord]:
        """Give samples the finished folders of others with the same scenario (a reordered or reshaped
        campaign): pairs of (sample, record found). All copies are made before any folder is replaced."""
        staged = []
        for sample, found in pairs:
            partial = self.runs / f".{sample.name}.partial-{os.getpid()}"
            shutil.rmtree(partial, ignore_errors=True)
            shutil.copytree(self.runs / found.sample, partial)
            _rename_run(partial, sample.data)
            rec = SampleRecord(**{**asdict(found), "sample": sample.name, "params": dict(sample.params)})
            (partial / RECORD).write_text(json.dumps(asdict(rec), indent=1) + "\n")
            staged.append((sample.name, partial, rec))
        for name, partial, _ in staged:
            self._move_into_place(partial, self.runs / name, name)
        return [rec for _, _, rec in staged]

    def write(self, sample, result: dict, failure: str) -> SampleRecord:
        """Write runs/<sample>/ whole: its run files and its record, replacing an older folder of that name."""
        rec = make_record(sample, result, failure)
        final = self.runs / sample.name
        partial = self.runs / f".{sample.name}.partial-{os.getpid()}"
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        for name, data in result.get("files", {}).items():
            (partial / Path(name).name).write_bytes(data)
        (partial / RECORD).write_text(json.dumps(asdict(rec), indent=1) + "\n")
        self._move_into_place(partial, final, sample.name)
        return rec

    def _move_into_place(self, partial: Path, final: Path, name: str) -> None:
        if final.exists():
            old = self.runs / f".{name}.old-{os.getpid()}"
            shutil.rmtree(old, ignore_errors=True)
            final.rename(old)
            partial.rename(final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            partial.rename(final)

    def write_summary(self, records: list[SampleRecord], keys: list[str], name: str = "summary.csv") -> Path:
        path = self.root / name
        partial = path.with_name(f".{name}.partial")
        with open(partial, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=["sample", *keys, *SUMMARY_TAIL])
            writer.writeheader()
            for rec in records:
                writer.writerow(rec.row(keys))
        partial.replace(path)
        return path


def _rename_run(folder: Path, data: dict) -> None:
    """A copied run folder takes the name and description of the sample it now belongs to (the scenario's
    physics, and so its hash, are the same)."""
    import tomllib

    from taxitest.scenario.toml_writer import dumps

    scenario, metrics = folder / "scenario.toml", folder / "metrics.json"
    if scenario.is_file():
        resolved = tomllib.loads(scenario.read_text())
        resolved.update(name=data.get("name", resolved.get("name")), description=data.get("description", ""))
        scenario.write_text(dumps(resolved))
    if metrics.is_file():
        values = json.loads(metrics.read_text())
        values["scenario"] = data.get("name", values.get("scenario"))
        metrics.write_text(json.dumps(values, indent=2, default=float) + "\n")


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("-inf" if value < 0 else "inf" if value > 0 else "nan")
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return value
