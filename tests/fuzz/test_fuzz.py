"""Fuzzing taxitest's inputs: a few hundred seeded mutants in CI, more on request.

    TAXITEST_FUZZ_CASES=3000 TAXITEST_FUZZ_SEED=7 pytest tests/fuzz -q      # a longer campaign
    python tests/fuzz/campaign.py --cases 1500                             # the same, with figures

Every mutant (tests/fuzz/mutator.py) goes through the real command line (`run --check`, `plan`,
`airport show`, `compare`, and short real runs) in this process: exit 0, 1 or 2 only, never a
traceback or a hang, never exit 0 on nonsense, bad input as one line, and a run's exit code equal to
its metrics' verdict (tests/fuzz/harness.py).
"""

from __future__ import annotations

import os
import re
from collections import Counter

import pytest

from harness import run_case, summary
from mutator import Mutator

SCALE = int(os.environ.get("TAXITEST_FUZZ_CASES", "0")) or None  # total cases; default: the CI figures below
SEED = int(os.environ.get("TAXITEST_FUZZ_SEED", "20240"))
STRICT = os.environ.get("TAXITEST_FUZZ_STRICT") == "1"
CI_CASES = {"scenario": 200, "cli": 60, "airport_file": 60, "short_run": 10}

# Findings in the airport reader and the plan command (the airportdata branch's) that are still open.
# They are printed, not failed; TAXITEST_FUZZ_STRICT=1 fails them too. None is open now: an edge's
# LineString coordinates, a runway whose two ends have one ident and `plan --turn-radius inf/1e300`
# are refused (tests/airport/test_airport_attacks.py).
AIRPORTDATA_OPEN: list[tuple[str, str, str]] = []  # (the mutant's label, the problem seen, what it is)


def _open_finding(label: str, problem: str) -> str | None:
    for pattern, seen, what in AIRPORTDATA_OPEN:
        if re.search(pattern, label) and re.search(seen, problem):
            return what
    return None


def _cases(kind: str) -> int:
    if SCALE is None:
        return CI_CASES[kind]
    return max(1, round(SCALE * CI_CASES[kind] / sum(CI_CASES.values())))


@pytest.mark.parametrize("kind", list(CI_CASES))
def test_fuzzed_inputs_never_crash_hang_or_pass_nonsense(kind, tmp_path, capsys):
    mutator = Mutator(SEED + list(CI_CASES).index(kind))
    cases = [run_case(getattr(mutator, kind)(), tmp_path / f"case{i}") for i in range(_cases(kind))]
    failed, known = [], []
    for case in cases:
        if case.problem is None:
            continue
        owner = None if STRICT else _open_finding(case.mutant.label, case.problem)
        (known if owner else failed).append((case, owner))
    with capsys.disabled():
        print(f"\nfuzz {kind} (seed {SEED}): " + summary(cases).splitlines()[0])
        for owner, n in Counter(owner for _, owner in known).most_common():
            example = next(c for c, o in known if o == owner)
            print(f"  open in airportdata: {owner}: {n} cases, e.g. {example.mutant.label}")
    assert not failed, "\n".join(f"{c.problem}: {c.mutant.label}\n  {c.stderr[-500:]}" for c, _ in failed)
    if kind == "short_run":  # real runs: each verdict was checked against its exit code
        assert sum(c.code == 1 for c in cases) >= len(cases) // 2
    else:  # the mutator does try nonsense
        assert sum(c.mutant.nonsense for c in cases) >= len(cases) // 3
