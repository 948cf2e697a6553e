"""Paired tests and effect sizes against SciPy and hand-worked samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from autocomplete3d.study.stats import compare, paired_t, reduction, wilcoxon


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paired_t_equals_scipy_ttest_rel(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(38.0, 4.0, 25)
    b = a - rng.normal(10.0, 3.0, 25)
    ours = paired_t(a, b)
    ref = sps.ttest_rel(a, b)
    assert ours.t == pytest.approx(ref.statistic, rel=1e-12)
    assert ours.p_value == pytest.approx(ref.pvalue, rel=1e-9)
    assert ours.df == 24
    ci = ref.confidence_interval(0.95)
    assert ours.ci95 == pytest.approx((ci.low, ci.high), rel=1e-9)


def test_paired_t_hand_worked_example():
    # d = 1, 2, 3, 4, 5: mean 3, sd sqrt(2.5), t = 3 / (sqrt(2.5) / sqrt(5)) = 3 sqrt(2)
    a = np.array([11.0, 12.0, 13.0, 14.0, 15.0])
    b = np.array([10.0, 10.0, 10.0, 10.0, 10.0])
    r = paired_t(a, b)
    assert r.mean_diff == pytest.approx(3.0)
    assert r.sd_diff == pytest.approx(math.sqrt(2.5))
    assert r.t == pytest.approx(3.0 * math.sqrt(2.0))
    assert r.cohens_dz == pytest.approx(3.0 / math.sqrt(2.5))
    assert r.p_value == pytest.approx(2 * sps.t.sf(3.0 * math.sqrt(2.0), 4))


def test_paired_t_sign_follows_manual_minus_assisted():
    a, b = [1.0, 2.0, 3.5], [2.0, 3.5, 4.0]
    assert paired_t(a, b).t < 0 < paired_t(b, a).t


@pytest.mark.parametrize("seed", [0, 3])
def test_wilcoxon_statistic_and_p_equal_scipy(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(30.0, 3.0, 18)
    b = a - rng.normal(1.0, 2.0, 18)
    ours = wilcoxon(a, b)
    ref = sps.wilcoxon(a, b)
    assert ours.statistic == pytest.approx(ref.statistic)
    assert ours.p_value == pytest.approx(ref.pvalue, rel=1e-12)
    n = ours.n_nonzero
    assert ours.w_plus + ours.w_minus == pytest.approx(n * (n + 1) / 2)


def test_rank_biserial_hand_worked_and_zeros_dropped():
    # d = 1, 2, 3, -4 and a zero: ranks 1..4, W+ = 6, W- = 4, r = (6 - 4) / 10.
    a = np.array([1.0, 2.0, 3.0, -4.0, 0.0]) + 10.0
    b = np.full(5, 10.0)
    w = wilcoxon(a, b)
    assert (w.n, w.n_nonzero, w.w_plus, w.w_minus) == (5, 4, 6.0, 4.0)
    assert w.rank_biserial == pytest.approx(0.2)
    # all differences positive: r = 1
    assert wilcoxon([3.0, 4.0, 5.0], [1.0, 1.0, 1.0]).rank_biserial == 1.0


def test_ties_use_average_ranks():
    # |d| = 1, 1, 2: ranks 1.5, 1.5, 3; d = +1, -1, +2 -> W+ = 4.5, W- = 1.5
    w = wilcoxon([2.0, 0.0, 3.0], [1.0, 1.0, 1.0])
    assert (w.w_plus, w.w_minus) == (4.5, 1.5)


def test_compare_and_reduction():
    c = compare([40.0, 38.0, 36.0], [26.0, 25.0, 22.0])
    assert c.manual_mean == pytest.approx(38.0)
    assert c.assisted_mean == pytest.approx(73.0 / 3)
    assert c.reduction == pytest.approx(1 - (73.0 / 3) / 38.0)
    d = c.to_dict()
    assert d["p_value"] == pytest.approx(sps.ttest_rel([40, 38, 36], [26, 25, 22]).pvalue)
    assert reduction(10.0, 5.0) == 0.5 and math.isnan(reduction(0.0, 1.0))


def test_degenerate_samples_are_reported_not_raised():
    c = compare([5.0, 6.0], [4.0, 5.0])  # constant difference: no spread
    assert c.t_test.p_value == 0.0 and math.isinf(c.t_test.t)
    assert c.to_dict()["t_test"]["t"] is None  # JSON-safe
    assert compare([], []).n == 0
    with pytest.raises(ValueError, match="same length"):
        paired_t([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="at least 2"):
        paired_t([1.0], [2.0])
