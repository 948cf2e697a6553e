"""Paired comparisons of the two conditions: paired t-test and Wilcoxon signed-rank test
with their effect sizes.

For pairs ``(manual_i, assisted_i)`` the differences are ``d_i = manual_i - assisted_i``
(positive: the assisted condition was lower, i.e. better for time, distance and turning).

* **paired t-test**: ``t = mean(d) / (sd(d) / sqrt(n))`` with ``n - 1`` degrees of freedom
  (``sd`` with ``ddof=1``), two-sided p from Student's t; the 95 % confidence interval of
  ``mean(d)``; effect size **Cohen's d_z** ``= mean(d) / sd(d)``.
* **Wilcoxon signed-rank**: zero differences are dropped (Wilcoxon's convention), the others
  ranked by ``|d|`` (average ranks for ties); ``W+`` and ``W-`` are the rank sums of the
  positive and negative differences; the statistic is ``min(W+, W-)`` and the two-sided p
  comes from :func:`scipy.stats.wilcoxon` (exact for small samples without ties, normal
  approximation otherwise); effect size the **matched-pairs rank-biserial correlation**
  ``r = (W+ - W-) / (W+ + W-)`` in [-1, 1] (Kerby 2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PairedT", "Wilcoxon", "Comparison", "paired_t", "wilcoxon", "compare", "reduction"]


def _pairs(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(a, dtype=float).reshape(-1)
    y = np.asarray(b, dtype=float).reshape(-1)
    if x.shape != y.shape:
        raise ValueError(f"paired samples must have the same length, got {x.size} and {y.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("paired samples must be finite")
    return x, y


@dataclass(frozen=True)
class PairedT:
    """Paired t-test of ``a - b``: statistic, degrees of freedom, two-sided p, mean
    difference with its 95 % CI, and Cohen's d_z (NaN where undefined)."""

    n: int
    mean_diff: float
    sd_diff: float
    t: float
    df: int
    p_value: float
    ci95: tuple[float, float]
    cohens_dz: float


@dataclass(frozen=True)
class Wilcoxon:
    """Wilcoxon signed-rank test of ``a - b``: the non-zero pairs used, ``W+``, ``W-``, the
    statistic ``min(W+, W-)``, two-sided p and the rank-biserial correlation."""

    n: int
    n_nonzero: int
    w_plus: float
    w_minus: float
    statistic: float
    p_value: float
    rank_biserial: float


def paired_t(a: Any, b: Any) -> PairedT:
    """Paired t-test of samples ``a`` (n,) and ``b`` (n,) (see the module docstring)."""
    from scipy import stats

    x, y = _pairs(a, b)
    n = int(x.size)
    if n < 2:
        raise ValueError(f"a paired t-test needs at least 2 pairs, got {n}")
    d = x - y
    mean = float(d.mean())
    sd = float(d.std(ddof=1))
    df = n - 1
    se = sd / math.sqrt(n)
    if se > 0.0:
        t = mean / se
        p = float(2.0 * stats.t.sf(abs(t), df))
        half = float(stats.t.ppf(0.975, df)) * se
        dz = mean / sd
    else:  # all differences equal: no spread to test against
        t = math.copysign(math.inf, mean) if mean != 0.0 else math.nan
        p = 0.0 if mean != 0.0 else math.nan
        half = 0.0
        dz = math.copysign(math.inf, mean) if mean != 0.0 else math.nan
    return PairedT(n, mean, sd, float(t), df, p, (mean - half, mean + half), float(dz))


def wilcoxon(a: Any, b: Any) -> Wilcoxon:
    """Wilcoxon signed-rank test of ``a`` (n,) against ``b`` (n,) (see the module docstring)."""
    from scipy import stats

    x, y = _pairs(a, b)
    d = x - y
    nz = d[d != 0.0]
    if nz.size == 0:
        return Wilcoxon(int(d.size), 0, 0.0, 0.0, 0.0, math.nan, math.nan)
    ranks = stats.rankdata(np.abs(nz))
    w_plus = float(ranks[nz > 0].sum())
    w_minus = float(ranks[nz < 0].sum())
    res = stats.wilcoxon(nz, zero_method="wilcox", alternative="two-sided")
    r = (w_plus - w_minus) / (w_plus + w_minus)
    return Wilcoxon(int(d.size), int(nz.size), w_plus, w_minus, min(w_plus, w_minus),
                    float(res.pvalue), float(r))


def reduction(manual_mean: float, assisted_mean: float) -> float:
    """Fractional reduction ``1 - assisted / manual`` (NaN if the manual mean is 0)."""
    return math.nan if manual_mean == 0.0 else 1.0 - assisted_mean / manual_mean


@dataclass(frozen=True)
class Comparison:
    """Manual vs assisted for one metric and one group of pairs."""

    n: int
    manual_mean: float
    manual_sd: float
    assisted_mean: float
    assisted_sd: float
    reduction: float
    t_test: PairedT | None
    wilcoxon: Wilcoxon | None

    @property
    def p_value(self) -> float:
        """The paired t-test's two-sided p (NaN with fewer than 2 pairs)."""
        return math.nan if self.t_test is None else self.t_test.p_value

    def to_dict(self) -> dict:
        """JSON-ready dict (NaN and infinities as ``None``)."""
        def clean(v):
            if isinstance(v, float):
                return v if math.isfinite(v) else None
            if isinstance(v, tuple):
                return [clean(u) for u in v]
            return v

        out = {"n": self.n, "manual_mean": self.manual_mean, "manual_sd": self.manual_sd,
               "assisted_mean": self.assisted_mean, "assisted_sd": self.assisted_sd,
               "reduction": self.reduction, "p_value": self.p_value}
        if self.t_test is not None:
            out["t_test"] = {k: getattr(self.t_test, k) for k in PairedT.__dataclass_fields__}
        if self.wilcoxon is not None:
            out["wilcoxon"] = {k: getattr(self.wilcoxon, k)
                               for k in Wilcoxon.__dataclass_fields__}
        return _deep_clean(out, clean)


def _deep_clean(obj, clean):
    if isinstance(obj, dict):
        return {k: _deep_clean(v, clean) for k, v in obj.items()}
    return clean(obj)


def compare(manual: Any, assisted: Any) -> Comparison:
    """Means, SDs, reduction and both paired tests of ``manual`` (n,) vs ``assisted`` (n,)."""
    x, y = _pairs(manual, assisted)
    n = int(x.size)
    if n == 0:
        nan = math.nan
        return Comparison(0, nan, nan, nan, nan, nan, None, None)
    mx, my = float(x.mean()), float(y.mean())
    sx = float(x.std(ddof=1)) if n > 1 else math.nan
    sy = float(y.std(ddof=1)) if n > 1 else math.nan
    t = paired_t(x, y) if n >= 2 else None
    return Comparison(n, mx, sx, my, sy, reduction(mx, my), t, wilcoxon(x, y))
