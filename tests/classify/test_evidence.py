"""Geometric evidence: helix-fit features of a path, and the logistic combiner."""

from __future__ import annotations

import numpy as np
import pytest

from autocomplete3d.classify.evidence import (
    FEATURE_NAMES,
    EvidenceCombiner,
    fit_combiner,
    geometric_features,
    path_from_velocity,
)
from autocomplete3d.geometry.helices import random_helix
from autocomplete3d.types import SHAPES, Shape


def _motion(shape: Shape, seed: int, noise: float = 0.02):
    p = random_helix(np.random.default_rng(seed), shape, t_ref_s=30.0)
    t = np.linspace(0.0, 30.0, 600)
    x = p.positions_at(t) + np.random.default_rng(seed + 1).normal(scale=noise, size=(len(t), 3))
    return t, np.gradient(x, t, axis=0)


def test_path_from_velocity_integrates_a_constant_speed():
    t = np.linspace(0.0, 2.0, 21)
    p = path_from_velocity(t, np.tile([1.0, -2.0, 0.5], (21, 1)))
    np.testing.assert_allclose(p[-1], [2.0, -4.0, 1.0])
    np.testing.assert_allclose(p[0], 0.0)


@pytest.mark.parametrize("shape", SHAPES)
def test_the_true_model_fits_best(shape):
    for seed in (0, 1):
        f = geometric_features(*_motion(shape, seed))
        assert f.shape == (len(FEATURE_NAMES),) and np.all(np.isfinite(f))
        rel = dict(zip(SHAPES, f[:3], strict=True))
        # The box model nests the circle (corners of the full radius) and the cone nests the
        # cylinder (zero slope), so only the simpler model is beaten by the richer one here.
        if shape is Shape.CYLINDER:
            assert rel[Shape.CYLINDER] < 0.02
        else:
            assert rel[shape] < 0.5 * rel[Shape.CYLINDER]


def test_a_straight_line_is_refused():
    t = np.linspace(0.0, 5.0, 50)
    with pytest.raises(ValueError, match="collinear"):
        geometric_features(t, np.tile([1.0, 0.0, 0.0], (50, 1)))


def test_combiner_learns_a_separable_rule_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    y = rng.integers(3, size=300)
    feats = rng.normal(size=(300, len(FEATURE_NAMES)))
    feats[:, 0] += 3.0 * (y == 0) - 3.0 * (y == 2)  # the evidence says it
    net = np.full((300, 3), 1.0 / 3.0)  # the network says nothing
    comb = fit_combiner(net, feats, y)
    assert np.mean(comb.probabilities(net, feats).argmax(1) == y) > 0.85
    again = fit_combiner(net, feats, y)
    np.testing.assert_array_equal(again.weight, comb.weight)  # deterministic
    comb.save(tmp_path)
    back = EvidenceCombiner.load(tmp_path)
    np.testing.assert_allclose(back.probabilities(net[:5], feats[:5]),
                               comb.probabilities(net[:5], feats[:5]))
    assert EvidenceCombiner.load(tmp_path / "missing") is None


def test_combiner_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="at least"):
        fit_combiner(np.ones((2, 3)) / 3, np.zeros((2, len(FEATURE_NAMES))), [0, 1])
    (tmp_path / "evidence.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not an evidence combiner"):
        EvidenceCombiner.load(tmp_path)


def test_classify_whole_checks_the_times_and_keeps_the_network_for_a_line():
    from autocomplete3d.recognise import classify_whole, default_classifier

    clf = default_classifier()
    assert clf.evidence_ is not None  # the shipped model has its combiner
    t, v = _motion(Shape.BOX, 3)
    with pytest.raises(ValueError, match="strictly increasing"):
        classify_whole(v, clf, t=t[::-1])
    with pytest.raises(ValueError, match="shape"):
        classify_whole(v, clf, t=t[:-1])
    line_t = np.linspace(0.0, 5.0, 60)
    line_v = np.tile([1.0, 0.5, 0.0], (60, 1))
    np.testing.assert_array_equal(classify_whole(line_v, clf, t=line_t),
                                  classify_whole(line_v, clf))
