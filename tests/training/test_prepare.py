"""Prefix examples from dataset motions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic_orbits import write_dataset

from autocomplete3d.changepoints import DETECTORS, detect
from autocomplete3d.dataset.io import load_dataset
from autocomplete3d.training.prepare import PrefixConfig, examples_from_motions


@pytest.fixture(scope="module")
def motions(tmp_path_factory):
    root = write_dataset(tmp_path_factory.mktemp("ds") / "data", n_pilots=2, per_pilot=3)
    return load_dataset(root).motions


def test_prefixes_end_at_change_points_and_angles(motions):
    cfg = PrefixConfig(detectors=("thesis",), max_changepoints=3, n_random=2)
    ex = examples_from_motions(motions, cfg, seed=0)
    kinds = np.asarray(ex.kinds)
    assert (kinds == "whole").sum() == len(motions)
    assert (kinds == "random").sum() == 2 * len(motions)
    for m in motions:
        mine = np.asarray(ex.motion_ids) == m.id
        cps = [c.index for c in detect(DETECTORS["thesis"](), m.t, m.velocity)]
        want = [i + 1 for i in cps[1:4]]
        got = [len(ex.sequences[i]) for i in np.flatnonzero(mine & (kinds == "changepoint"))]
        assert got == want
        assert ex.changepoint_rank[mine & (kinds == "changepoint")].tolist() == list(
            range(2, 2 + len(want))
        )
        for i in np.flatnonzero(mine):
            seq = ex.sequences[i]
            np.testing.assert_array_equal(seq, m.velocity[: len(seq)])
            assert ex.labels[i] == ["cylinder", "cone", "box"].index(m.shape.value)
            assert ex.pilot_ids[i] == m.pilot_id
    rnd = kinds == "random"
    deg = np.degrees(ex.orbit_rad[rnd])
    assert np.all(deg >= 120 - 1e-6) and np.all(deg <= 360 + 5)


def test_random_prefixes_are_seeded(motions):
    cfg = PrefixConfig(detectors=(), n_random=3, whole=False)
    a = examples_from_motions(motions, cfg, seed=1)
    b = examples_from_motions(motions, cfg, seed=1)
    c = examples_from_motions(motions, cfg, seed=2)
    la, lb, lc = ([len(s) for s in e.sequences] for e in (a, b, c))
    assert la == lb and la != lc


def test_motion_weights_sum_to_one_per_motion(motions):
    ex = examples_from_motions(motions, PrefixConfig(detectors=("thesis",)), seed=0)
    w = ex.motion_weights()
    ids = np.asarray(ex.motion_ids)
    for m in motions:
        assert w[ids == m.id].sum() == pytest.approx(1.0)


def test_subset_and_readonly_views(motions):
    ex = examples_from_motions(motions, PrefixConfig(detectors=()), seed=0)
    sub = ex.subset(np.asarray(ex.kinds) == "whole")
    assert len(sub) == len(motions) and set(sub.kinds) == {"whole"}
    with pytest.raises(ValueError):
        sub.sequences[0][0, 0] = 1.0


def test_parallel_detection_matches_serial(motions):
    cfg = PrefixConfig(detectors=("thesis", "turn"), n_random=0, whole=False)
    a = examples_from_motions(motions, cfg, workers=1)
    b = examples_from_motions(motions, cfg, workers=2)
    assert [len(s) for s in a.sequences] == [len(s) for s in b.sequences]


@pytest.mark.parametrize(
    "kwargs, word",
    [({"detectors": ("magic",)}, "detector"), ({"n_random": -1}, "n_random"),
     ({"min_orbit_rad": 3.0, "max_orbit_rad": 2.0}, "min_orbit_rad"),
     ({"detectors": (), "n_random": 0, "whole": False}, "no prefixes"),
     ({"max_orbit_rad": math.inf}, "max_orbit_rad")],
)  # fmt: skip
def test_config_rejects_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        PrefixConfig(**kwargs)


def test_no_motions():
    with pytest.raises(ValueError, match="no motions"):
        examples_from_motions([])
