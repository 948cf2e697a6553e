"""Calibration of a classifier's confidence: reliability bins and expected calibration error.

A top-label confidence is calibrated when, of the decisions taken at confidence ``p``, a
share ``p`` is right. :func:`reliability_bins` sorts decisions into equal-width confidence
bins and gives, per bin, how many fell in it, their mean confidence and the share right:
the reliability diagram. Its :attr:`~ReliabilityBins.ece` is the expected calibration
error, the count-weighted mean gap between the two (the same as
:func:`autocomplete3d.training.report.expected_calibration_error` for the same bins).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ReliabilityBins", "reliability_bins", "top_label"]


@dataclass(frozen=True, eq=False)
class ReliabilityBins:
    """Decisions sorted by confidence into equal-width bins of ``[0, 1]``.

    Attributes
    ----------
    edges : np.ndarray
        (k + 1,) bin edges, 0 to 1; a confidence of exactly 1 falls in the last bin.
    counts : np.ndarray
        (k,) decisions per bin (int).
    confidence : np.ndarray
        (k,) mean confidence per bin (NaN where empty).
    accuracy : np.ndarray
        (k,) share of right decisions per bin (NaN where empty).
    """

    edges: np.ndarray
    counts: np.ndarray
    confidence: np.ndarray
    accuracy: np.ndarray

    @property
    def n(self) -> int:
        """Number of decisions."""
        return int(self.counts.sum())

    @property
    def ece(self) -> float:
        """Expected calibration error: sum over bins of ``|accuracy - confidence|`` weighted
        by the bin's share of decisions (NaN without decisions)."""
        if self.n == 0:
            return float("nan")
        full = self.counts > 0
        gap = np.abs(self.accuracy[full] - self.confidence[full])
        return float(np.sum(self.counts[full] / self.n * gap))

    def to_dict(self) -> dict:
        """JSON-ready: edges, counts, confidence and accuracy (``None`` for empty bins),
        ``n`` and ``ece``."""

        def floats(a: np.ndarray) -> list:
            return [None if not np.isfinite(x) else float(x) for x in a]

        return {"edges": [float(x) for x in self.edges], "counts": self.counts.tolist(),
                "confidence": floats(self.confidence), "accuracy": floats(self.accuracy),
                "n": self.n, "ece": None if self.n == 0 else self.ece}


def reliability_bins(confidence, correct, n_bins: int = 10) -> ReliabilityBins:
    """The :class:`ReliabilityBins` of decisions with top-label ``confidence`` (m,) in
    [0, 1] and ``correct`` (m,) bool (whether each decision's top label is right)."""
    if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 1:
        raise ValueError(f"n_bins must be a positive integer; got {n_bins!r}")
    conf = np.asarray(confidence, dtype=float).reshape(-1)
    right = np.asarray(correct)
    if right.shape != conf.shape:
        raise ValueError(f"correct must have the shape of confidence {conf.shape}; "
                         f"got {right.shape}")
    if not np.all(np.isfinite(conf)) or np.any((conf < 0.0) | (conf > 1.0)):
        bad = conf[~(np.isfinite(conf) & (conf >= 0.0) & (conf <= 1.0))][0]
        raise ValueError(f"confidence must be in [0, 1]; got {bad!r}")
    right = right.astype(bool)
    k = int(n_bins)
    which = np.minimum((conf * k).astype(int), k - 1)
    counts = np.bincount(which, minlength=k)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_conf = np.bincount(which, weights=conf, minlength=k) / counts
        acc = np.bincount(which, weights=right.astype(float), minlength=k) / counts
    return ReliabilityBins(np.linspace(0.0, 1.0, k + 1), counts.astype(np.int64), mean_conf,
                           acc)


def top_label(proba, y_true) -> tuple[np.ndarray, np.ndarray]:
    """Top-label confidence (m,) and whether the top label is right (m,) bool, of
    probabilities ``proba`` (m, c) against true class indices ``y_true`` (m,)."""
    p = np.asarray(proba, dtype=float)
    y = np.asarray(y_true)
    if p.ndim != 2 or y.shape != (len(p),):
        raise ValueError(f"proba must be (m, c) and y_true (m,); got {p.shape} and {y.shape}")
    return p.max(axis=1), p.argmax(axis=1) == y
