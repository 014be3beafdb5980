"""Designs (grid, random, LHS, Sobol'), the distributions' inverse CDFs and Clopper-Pearson intervals, by known
answers."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from taxitest.campaign.plan import design, unit_points
from taxitest.campaign.spec import Parameter
from taxitest.campaign.stats import clopper_pearson


def test_uniform_loguniform_and_choice_quantiles():
    u = Parameter("a", "uniform", low=-3.0, high=1.0)
    assert u.from_unit(0.0) == -3.0 and u.from_unit(0.5) == -1.0 and u.from_unit(0.25) == -2.0
    lg = Parameter("b", "loguniform", low=1e-3, high=1e1)
    assert lg.from_unit(0.5) == pytest.approx(0.1, rel=1e-12) and lg.from_unit(0.25) == pytest.approx(1e-2, rel=1e-12)
    c = Parameter("c", "choice", values=("x", "y", "z"))
    assert [c.from_unit(q) for q in (0.0, 0.33, 0.34, 0.999999)] == ["x", "x", "y", "z"]
    assert Parameter("h", "uniform", low=5.0, high=30.0, integer=True).from_unit(0.51) == 18


def test_truncated_normal_quantiles():
    n = Parameter("n", "normal", mu=1.0, sigma=2.0)
    assert n.from_unit(0.5) == pytest.approx(1.0) and n.from_unit(norm.cdf(1.0)) == pytest.approx(3.0)
    t = Parameter("t", "normal", mu=0.0, sigma=1.0, low=0.0, high=1.0)
    assert t.from_unit(0.0) == pytest.approx(0.0) and t.from_unit(1.0 - 1e-15) == pytest.approx(1.0)
    # the median of N(0, 1) truncated to [0, 1]: Φ⁻¹((Φ(0) + Φ(1)) / 2)
    assert t.from_unit(0.5) == pytest.approx(norm.ppf((0.5 + norm.cdf(1.0)) / 2))
    assert t.search_box() == (0.0, 1.0)
    assert Parameter("w", "normal", mu=8.0, sigma=1.0).search_box() == (5.0, 11.0)


def test_grid_is_every_combination_in_order():
    class C:
        method = "grid"

    params = (Parameter("a", "values", values=(1, 2)), Parameter("b", "values", values=("x", "y", "z")))
    points = design(C, params)
    assert points == [{"a": a, "b": b} for a in (1, 2) for b in ("x", "y", "z")]


def test_latin_hypercube_hits_every_stratum_once():
    pts = unit_points("lhs", 20, 3, seed=4)
    for d in range(3):
        assert sorted(np.floor(pts[:, d] * 20).astype(int)) == list(range(20))


def test_sobol_and_random_are_reproducible_and_random_keeps_its_first_points():
    assert np.array_equal(unit_points("sobol", 16, 2, 7), unit_points("sobol", 16, 2, 7))
    assert not np.array_equal(unit_points("sobol", 16, 2, 7), unit_points("sobol", 16, 2, 8))
    assert np.array_equal(unit_points("random", 10, 2, 3), unit_points("random", 20, 2, 3)[:10])
    pts = unit_points("sobol", 64, 2, 1)
    assert pts.min() >= 0 and pts.max() < 1
    # a scrambled Sobol' set of 64 points puts exactly 16 in each quarter of [0, 1)
    assert np.bincount((pts[:, 0] >= 0.5) * 2 + (pts[:, 1] >= 0.5)).tolist() == [16, 16, 16, 16]


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        (0, 10, 0.0, 1 - 0.025 ** (1 / 10)),  # closed form at k = 0
        (10, 10, 0.025 ** (1 / 10), 1.0),  # and at k = n
        (3, 10, 0.06673951, 0.65245285),  # tabulated
        (1, 2, 0.01257912, 0.98742088),
    ],
)
def test_clopper_pearson_known_answers(k, n, low, high):
    e = clopper_pearson(k, n)
    assert e.p == k / n
    assert e.low == pytest.approx(low, abs=1e-7) and e.high == pytest.approx(high, abs=1e-7)


def test_clopper_pearson_interval_is_exact_at_its_ends():
    from scipy.stats import binom

    e = clopper_pearson(4, 25)
    assert binom.sf(3, 25, e.low) == pytest.approx(0.025, abs=1e-9)  # P(X >= 4 | p_low)
    assert binom.cdf(4, 25, e.high) == pytest.approx(0.025, abs=1e-9)  # P(X <= 4 | p_high)
    assert math.isnan(clopper_pearson(0, 0).p)
