"""The positions of the paper runs at every 10th control step and the last, as a trusted tree gave them (issue 15:
per-step work fused and vectorised without changing results); tests/test_same_positions.py runs them again
and compares. Runs are made with the numeric kernels pinned (tests/pinned_kernels.py), so the baseline holds
on any x86-64 machine.

    python tests/paper_positions.py --write    # regenerate paper_positions.npz (from a tree you trust)
    python tests/paper_positions.py --ulp      # how far each run moves when the MPC's predicted states are one
                                               # ulp off (what a kernel with other last bits would do)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BASELINE = Path(__file__).with_name("fixtures") / "paper_positions.npz"
JSBSIM_RUNS = ("klaf_c172p_mpc_none.toml", "klaf_c172p_mpc_crosswind_obstacles.toml")
EVERY = 10  # control steps between kept positions (and the last one): a change at any step carries on to later ones


def paper_runs() -> list[Path]:
    """The paper's unicycle scenarios and the JSBSim c172p runs without and with crosswind + obstacles."""
    return sorted((ROOT / "scenarios").glob("*.toml")) + [ROOT / "scenarios" / "jsbsim" / n for n in JSBSIM_RUNS]


class _Positions:
    """A sink that keeps the plant's position at each control step, at full precision (the log has 9 digits)."""

    def __init__(self):
        self.xy: list[tuple[float, float]] = []

    def start(self, info):
        pass

    def update(self, record):
        self.xy.append((float(record.x[0]), float(record.x[1])))

    def close(self):
        pass


def positions_of(path: Path, out_dir: Path) -> np.ndarray:
    """(steps, 2) [m] of one run, plots off, in an interpreter with the numeric kernels pinned."""
    from pinned_kernels import call_pinned

    return call_pinned(__file__, "positions_here", path, out_dir)


def positions_here(path: Path, out_dir: Path) -> np.ndarray:
    """(steps, 2) [m] of one run in this interpreter, plots off."""
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    sink = _Positions()
    run_scenario(load_scenario(path), out_dir / path.stem, sinks=[sink], progress=False, plots=False)
    return np.array(sink.xy, dtype=float).reshape(-1, 2)


def positions_one_ulp_off(path: Path, out_dir: Path) -> np.ndarray:
    """positions_here with every x⁺ of the MPC's linearisation (dynamics.Rk4Jacobians.linearise) moved one ulp up:
    the smallest change a different numeric kernel could make."""
    from taxitest import dynamics

    exact = dynamics.Rk4Jacobians.linearise

    def one_ulp_off(self, x, u, d=(0.0, 0.0)):
        x_next, a, b, heading = exact(self, x, u, d)
        return np.nextafter(x_next, np.inf), a, b, heading

    dynamics.Rk4Jacobians.linearise = one_ulp_off
    try:
        return positions_here(path, out_dir)
    finally:
        dynamics.Rk4Jacobians.linearise = exact


def kept(xy: np.ndarray) -> np.ndarray:
    """The rows of a run's positions that the baseline keeps: every EVERY-th control step and the last."""
    return xy[np.unique(np.r_[np.arange(0, len(xy), EVERY), len(xy) - 1])] if len(xy) else xy


def baseline_arrays(runs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for name, xy in runs.items():
        out[name] = kept(xy)
        out[f"{name}__steps"] = np.array(len(xy))
    return out


def ulp_sensitivity() -> int:
    """Print each paper run's largest distance [m] from the baseline with its predictions one ulp off."""
    from pinned_kernels import call_pinned

    with tempfile.TemporaryDirectory() as tmp, np.load(BASELINE) as z:
        for path in paper_runs():
            got = call_pinned(__file__, "positions_one_ulp_off", path, Path(tmp))
            steps = int(z[f"{path.stem}__steps"])
            moved = (f"{len(got)} steps instead of {steps}" if len(got) != steps
                     else f"{float(np.max(np.abs(kept(got) - z[path.stem]))):.3g} m")
            print(f"{path.stem}: {moved}", flush=True)
    return 0


def main(argv: list[str]) -> int:
    if argv == ["--ulp"]:
        return ulp_sensitivity()
    if argv != ["--write"]:
        print(__doc__)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data = {p.stem: positions_of(p, Path(tmp)) for p in paper_runs()}
    np.savez_compressed(BASELINE, **baseline_arrays(data))
    print(f"wrote {BASELINE} ({len(data)} runs, {sum(len(v) for v in data.values())} steps)")
    return 0


if __name__ == "__main__":
    sys.path[:0] = [str(ROOT), str(Path(__file__).parent)]
    raise SystemExit(main(sys.argv[1:]))
