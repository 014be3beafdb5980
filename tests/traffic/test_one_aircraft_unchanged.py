"""Traffic composes the runner's per-vehicle Stack; a scenario without traffic must run exactly as before.

paper_metrics.json holds the paper scenarios' metrics (all but the wall-time figures, and the log's row
count) from the tree before traffic was wired in (tests/traffic/paper_baseline.py makes it). Each scenario
is run again here and must give the same values (floats to 1e-9 relative: the same arithmetic on the same
inputs).
"""

from __future__ import annotations

import json
import math

import pytest
from paper_baseline import BASELINE, metrics_of, paper_scenarios

pytestmark = pytest.mark.slow
EXPECTED = json.loads(BASELINE.read_text())
ADDED = ("applied_slack_steps",)  # metrics added since the baseline was made (issue 11); every old one is compared


def same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        if a is None or b is None:
            return a is b
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def test_the_baseline_covers_every_paper_scenario():
    assert sorted(EXPECTED) == [p.name for p in paper_scenarios()]


@pytest.mark.parametrize("path", paper_scenarios(), ids=lambda p: p.stem)
def test_a_paper_scenario_gives_the_metrics_it_gave_before_traffic(path, tmp_path):
    got = metrics_of(path, tmp_path)
    want = EXPECTED[path.name]
    keys = set(want) | (set(got) - set(ADDED))
    changed = {k: (want.get(k), got.get(k)) for k in keys if not same(want.get(k), got.get(k))}
    assert not changed, changed
