import numpy as np
import pytest

from autocomplete3d.calibration import reliability_bins, top_label
from autocomplete3d.training.report import expected_calibration_error


def test_ece_of_known_probabilities():
    # bin 0.9-1: confidence 0.9, half right (gap 0.4); bin 0.6-0.7: confidence 0.6, all right
    # (gap 0.4); each holds half the decisions
    bins = reliability_bins([0.9, 0.9, 0.6, 0.6], [True, False, True, True])
    assert bins.ece == pytest.approx(0.4)
    assert bins.counts[9] == 2 and bins.counts[6] == 2
    assert bins.accuracy[9] == pytest.approx(0.5) and bins.confidence[6] == pytest.approx(0.6)


def test_calibrated_decisions_have_no_error():
    conf = np.full(10, 0.8)
    right = np.arange(10) < 8
    assert reliability_bins(conf, right).ece == pytest.approx(0.0, abs=1e-12)


def test_bins_sum_to_the_count_and_cover_both_ends():
    rng = np.random.default_rng(3)
    conf = np.concatenate([[0.0, 1.0], rng.uniform(size=200)])
    bins = reliability_bins(conf, rng.uniform(size=202) < 0.5, n_bins=10)
    assert bins.n == 202 and int(bins.counts.sum()) == 202
    assert bins.counts[0] >= 1 and bins.counts[-1] >= 1
    assert bins.edges[0] == 0.0 and bins.edges[-1] == 1.0 and len(bins.edges) == 11
    empty = reliability_bins([0.95], [True])
    assert np.isnan(empty.accuracy[0]) and empty.to_dict()["accuracy"][0] is None


def test_ece_agrees_with_the_training_report():
    rng = np.random.default_rng(0)
    logits = rng.normal(size=(300, 3)) * 2.0
    proba = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    y = rng.integers(0, 3, size=300)
    conf, right = top_label(proba, y)
    assert reliability_bins(conf, right, n_bins=15).ece == pytest.approx(
        expected_calibration_error(proba, y, n_bins=15), abs=1e-12)


def test_no_decisions_and_bad_input():
    assert np.isnan(reliability_bins([], []).ece)
    with pytest.raises(ValueError, match="confidence must be in"):
        reliability_bins([1.2], [True])
    with pytest.raises(ValueError, match="n_bins"):
        reliability_bins([0.5], [True], n_bins=0)
    with pytest.raises(ValueError, match="shape"):
        reliability_bins([0.5, 0.6], [True])
