"""Issue 15: the per-step work was fused and vectorised (compiled map cached on disk, parameters written in
place, RK4 Jacobians and barrier rows in one pass, cached JSBSim property handles) without changing results.

tests/fixtures/paper_positions.npz holds the plant's position at every 10th control step (and the last) of
each paper run (the unicycle scenarios and the JSBSim c172p without and with crosswind + obstacles). It was
made from main before that work (57722fc) and remade, with the numeric kernels pinned
(tests/pinned_kernels.py), from main at 4985e9a, which had stayed within 1e-6 m of the first on the machine
that made it, once a second machine class (AVX2 instead of AVX-512) gave 6e-6 m from the same tree; tests/
paper_positions.py makes it. Each run here must have the same number of steps and stay within 1e-6 m of it at
every kept step.
"""

from __future__ import annotations

import numpy as np
import pytest
from paper_positions import BASELINE, kept, paper_runs, positions_of

pytestmark = pytest.mark.slow
TOLERANCE_M = 1e-6


def _marks(path):
    return [pytest.mark.jsbsim] if path.parent.name == "jsbsim" else []


def test_the_baseline_covers_every_paper_run():
    with np.load(BASELINE) as z:
        assert sorted(f for f in z.files if not f.endswith("__steps")) == sorted(p.stem for p in paper_runs())


@pytest.mark.parametrize("path", [pytest.param(p, marks=_marks(p), id=p.stem) for p in paper_runs()])
def test_a_paper_run_keeps_its_positions_within_a_micrometre(path, tmp_path):
    with np.load(BASELINE) as z:
        want, steps = z[path.stem], int(z[f"{path.stem}__steps"])
    got = positions_of(path, tmp_path)
    assert len(got) == steps
    got = kept(got)
    worst = float(np.max(np.abs(got - want)))
    assert worst <= TOLERANCE_M, f"{path.stem}: {worst:.3g} m from the baseline"
