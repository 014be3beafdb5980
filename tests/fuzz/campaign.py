"""A local fuzz campaign: `python tests/fuzz/campaign.py --cases 1500 [--seed 1]` prints its figures.

Mutants are drawn as in the CI suite (tests/fuzz/test_fuzz.py): scenario files and --set values,
command-line arguments, and the airport file, and short real runs of plausible mutants, in the
proportions 12 / 4 / 4 / 1.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import run_case, summary  # noqa: E402
from mutator import Mutator  # noqa: E402


def draw(mutator: Mutator, n: int):
    kinds = ["scenario"] * 12 + ["cli"] * 4 + ["airport_file"] * 4 + ["short_run"]
    for i in range(n):
        yield kinds[i % len(kinds)], getattr(mutator, kinds[i % len(kinds)])()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--verbose", action="store_true", help="print every case")
    args = parser.parse_args()
    mutator = Mutator(args.seed)
    cases, by_kind = [], Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (kind, mutant) in enumerate(draw(mutator, args.cases)):
            case = run_case(mutant, Path(tmp) / f"case{i}")
            cases.append(case)
            by_kind[(kind, case.code)] += 1
            if args.verbose or case.problem:
                print(f"[{i}] {kind} exit {case.code} {case.seconds:.2f}s {mutant.label[:90]}"
                      + (f"  <-- {case.problem}" if case.problem else ""), flush=True)
                if case.problem and case.stderr:
                    print("    " + case.stderr.strip().splitlines()[-1][:300], flush=True)
    print(summary(cases))
    print("by kind:", ", ".join(f"{k} exit {c}: {n}" for (k, c), n in sorted(by_kind.items(), key=str)))
    return 1 if any(c.problem for c in cases) else 0


if __name__ == "__main__":
    raise SystemExit(main())
