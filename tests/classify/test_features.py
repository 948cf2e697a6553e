"""Feature normalisation is invariant to what varies between pilots; augmentation is seeded."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from autocomplete3d.classify.features import (
    AugmentConfig,
    FeatureConfig,
    Motions,
    augment,
    features,
    stretch_time,
)


def helix(rate_hz=20.0, speed=1.5, radius=4.0, turns=0.75, climb=0.2, shrink=0.0, yaw=0.0):
    """Velocity of a (possibly shrinking) circular helix flown counter-clockwise."""
    duration = turns * 2 * np.pi * radius / speed
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    s = speed / radius * t
    r = 1.0 - shrink * t / duration
    v = np.column_stack(
        [-np.sin(s + yaw) * r * speed, np.cos(s + yaw) * r * speed, np.full(len(t), climb)]
    )
    return v


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


@pytest.mark.parametrize("channels", ["velocity", "kinematic"])
@pytest.mark.parametrize("resampling", ["interpolate", "paa"])
def test_invariant_to_yaw_speed_and_mirror(channels, resampling):
    cfg = FeatureConfig(channels=channels, resampling=resampling)
    v = helix(shrink=0.4)
    ref = features(v, cfg)[0]
    assert ref.shape == (200, cfg.n_channels)
    rotated = v @ rot_z(2.1).T
    mirrored = v * np.array([1.0, -1.0, 1.0])
    scaled = v * 3.7
    for other in (rotated, mirrored, scaled, (rotated * 0.4) * np.array([1, -1, 1])):
        np.testing.assert_allclose(features(other, cfg)[0], ref, atol=1e-5)


def test_climb_sign_is_kept():
    cfg = FeatureConfig()
    up, down = features([helix(climb=0.3), helix(climb=-0.3)], cfg)
    assert np.all(up[:, 2] > 0) and np.all(down[:, 2] < 0)


def test_interpolate_is_nearly_invariant_to_sample_rate():
    cfg = FeatureConfig(resampling="interpolate")
    a, b = features([helix(rate_hz=10.0), helix(rate_hz=50.0)], cfg)
    assert np.max(np.abs(a - b)) < 0.05
    # the thesis's Algorithm 2 zero-pads short motions, so it is not
    paa = FeatureConfig(resampling="paa")
    a, b = features([helix(rate_hz=5.0), helix(rate_hz=50.0)], paa)
    assert np.max(np.abs(a - b)) > 0.5


def test_normalised_speed_and_heading():
    x = features(helix(speed=2.5, yaw=1.0), FeatureConfig(channels="velocity"))[0]
    np.testing.assert_allclose(np.linalg.norm(x, axis=1).mean(), 1.0, rtol=1e-6)
    head = x[:5, :2].sum(axis=0)
    assert abs(np.arctan2(head[1], head[0])) < 1e-6
    turning = np.sum(x[:-1, 0] * x[1:, 1] - x[:-1, 1] * x[1:, 0])
    assert turning > 0


def test_no_normalisation_keeps_units():
    v = helix(speed=2.0, climb=0.0)
    x = features(v, FeatureConfig(normalise=False, channels="velocity"))[0]
    np.testing.assert_allclose(np.linalg.norm(x, axis=1), 2.0, rtol=1e-3)


def test_kinematic_turn_channel_counts_turns():
    x = features(helix(turns=1.0, climb=0.0), FeatureConfig())[0]
    assert x[1:, 4].sum() / 200 == pytest.approx(1.0, rel=0.05)  # one turn per sequence
    np.testing.assert_allclose(x[:, 3], 1.0, rtol=1e-3)  # constant horizontal speed


def test_zero_motion_does_not_fail():
    x = features(np.zeros((30, 3)), FeatureConfig(resampling="paa"))
    assert np.all(x == 0)


def test_batch_equals_single():
    vs = [helix(turns=0.5), helix(turns=1.2, shrink=0.3), helix(rate_hz=33)]
    batch = features(vs)
    for i, v in enumerate(vs):
        np.testing.assert_allclose(features(v)[0], batch[i], atol=1e-7)


def test_augment_is_seeded_and_changes_the_motion():
    v = helix()
    a1 = augment(v, np.random.default_rng(3))
    a2 = augment(v, np.random.default_rng(3))
    a3 = augment(v, np.random.default_rng(4))
    np.testing.assert_array_equal(a1, a2)
    assert a1.shape != a3.shape or not np.allclose(a1, a3)
    stretched = augment(v, np.random.default_rng(0), AugmentConfig(time_stretch=(2.0, 2.0)))
    assert stretched.shape[0] == pytest.approx(2 * v.shape[0], abs=1)


def test_augment_without_perturbation_is_identity():
    cfg = AugmentConfig(
        yaw=False, mirror=False, tilt_max_rad=0.0, speed_scale=(1.0, 1.0),
        time_stretch=(1.0, 1.0), speed_wobble=0.0, noise=0.0,
    )  # fmt: skip
    v = helix()
    np.testing.assert_allclose(augment(v, np.random.default_rng(0), cfg), v)


def test_augment_lead_in_is_a_straight_approach_before_the_motion():
    cfg = AugmentConfig(
        yaw=False, mirror=False, tilt_max_rad=0.0, speed_scale=(1.0, 1.0),
        time_stretch=(1.0, 1.0), speed_wobble=0.0, noise=0.0, lead_in=1.0, lead_in_fraction=0.2,
    )  # fmt: skip
    v = helix()
    speed = float(np.mean(np.linalg.norm(v, axis=1)))
    lengths = set()
    for seed in range(20):
        a = augment(v, np.random.default_rng(seed), cfg)
        k = len(a) - len(v)
        lengths.add(k)
        assert 0 <= k <= 0.2 * len(v)
        np.testing.assert_allclose(a[k:], v)  # the motion itself is untouched
        if k:
            lead = a[:k]
            np.testing.assert_allclose(lead, np.tile(lead[0], (k, 1)))  # straight, steady
            assert np.linalg.norm(lead[0]) == pytest.approx(speed)
            first = v[0] / np.linalg.norm(v[0])
            assert lead[0] @ first >= -1e-9  # within 90 degrees of the first command
    assert len(lengths) > 5
    # Off (the default): no lead-in.
    off = replace(cfg, lead_in=0.0)
    np.testing.assert_allclose(augment(v, np.random.default_rng(3), off), v)


def test_augment_tilt_stays_within_bound():
    v = np.tile([1.0, 0.0, 0.0], (50, 1))
    cfg = AugmentConfig(yaw=False, mirror=False, speed_scale=(1, 1), time_stretch=(1, 1),
                        speed_wobble=0.0, noise=0.0, tilt_max_rad=0.1)  # fmt: skip
    for seed in range(20):
        a = augment(v, np.random.default_rng(seed), cfg)
        assert abs(np.arcsin(a[0, 2])) <= 0.1 + 1e-9


def test_stretch_time_keeps_endpoints():
    v = helix()
    s = stretch_time(v, 0.5)
    np.testing.assert_allclose(s[[0, -1]], v[[0, -1]])


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"length": 4}, "length"),
        ({"resampling": "cubic"}, "resampling"),
        ({"channels": "rgb"}, "channels"),
        ({"smoothing": -1}, "smoothing"),
        ({"smoothing": 51}, "smoothing"),
        ({"smoothing": 2.5}, "smoothing"),
    ],
)
def test_feature_config_rejects_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        FeatureConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, word",
    [({"tilt_max_rad": -1}, "tilt_max_rad"), ({"speed_scale": (2, 1)}, "speed_scale"),
     ({"noise": -0.1}, "noise"), ({"speed_wobble": 1.5}, "speed_wobble"),
     ({"lead_in": 1.5}, "lead_in"), ({"lead_in_fraction": -0.1}, "lead_in_fraction")],
)  # fmt: skip
def test_augment_config_rejects_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        AugmentConfig(**kwargs)


def test_bad_motions_are_rejected():
    with pytest.raises(ValueError, match=r"\(m, 3\)"):
        features(np.zeros((10, 2)))
    with pytest.raises(ValueError, match="NaN"):
        features(np.full((10, 3), np.nan))
    with pytest.raises(ValueError, match="empty"):
        features([])
    with pytest.raises(ValueError, match="rng"):
        features(helix(), augmentation=AugmentConfig())


def test_smoothing_removes_a_weave_and_keeps_the_orbit():
    clean = helix(turns=0.6)
    t = np.arange(len(clean)) / 20.0
    weave = clean.copy()
    # a pilot's correction swinging +-0.6 m/s across the path every 1.25 s (25 of the 200
    # resampled samples of this 10 s motion)
    normal = np.column_stack([clean[:, 1], -clean[:, 0], np.zeros(len(t))]) / 1.5
    weave += 0.6 * np.sign(np.sin(2 * np.pi * t / 1.25))[:, None] * normal
    for channels in ("geometric", "axis"):
        raw = FeatureConfig(channels=channels)
        smooth = FeatureConfig(channels=channels, smoothing=25)
        err_raw = np.abs(features(weave, raw) - features(clean, raw)).mean()
        err_smooth = np.abs(features(weave, smooth) - features(clean, smooth)).mean()
        assert err_smooth < 0.5 * err_raw
    # width 0 and 1 change nothing
    for w in (0, 1):
        np.testing.assert_array_equal(features(weave, FeatureConfig(channels="axis", smoothing=w)),
                                      features(weave, FeatureConfig(channels="axis")))


@pytest.mark.parametrize("config", [
    FeatureConfig(channels="axis"), FeatureConfig(channels="kinematic", smoothing=5),
    FeatureConfig(resampling="paa", channels="velocity"),
], ids=["axis", "smoothed", "paa"])
def test_prefixes_give_the_features_of_the_arrays(config):
    """The leading parts of a few motions, short and long (anti-aliased: > 2 n samples),
    read from the source's concatenation and running sums: the very same numbers."""
    rng = np.random.default_rng(3)
    vs = [helix(turns=1.5, rate_hz=60), np.zeros((0, 3)), helix(turns=0.4), helix(rate_hz=90)]
    vs = [v + rng.normal(0.0, 0.05, v.shape) for v in vs]
    source = Motions.of(vs)
    which = [0, 2, 0, 3, 0, 2, 3]
    lengths = [5, 17, 401, 1, len(vs[0]), len(vs[2]), len(vs[3])]
    prefixes = source.prefixes(which, lengths)
    arrays = [vs[i][:k] for i, k in zip(which, lengths, strict=True)]
    assert len(prefixes) == len(arrays)
    for a, b in zip(prefixes, arrays, strict=True):
        np.testing.assert_array_equal(a, b)
    assert max(len(a) for a in arrays) > 2 * config.length  # the anti-alias path is taken
    np.testing.assert_array_equal(features(prefixes, config), features(arrays, config))


def test_prefixes_are_checked():
    with pytest.raises(ValueError, match="NaN"):
        Motions.of([np.full((4, 3), np.nan)])
    with pytest.raises(ValueError, match=r"\(m, 3\)"):
        Motions.of([np.zeros((4, 2))])
    source = Motions.of([np.ones((4, 3)), np.zeros((0, 3))])
    for which, lengths in [([0], [5]), ([1], [1]), ([0], [0]), ([2], [1]), ([0, 0], [1])]:
        with pytest.raises(ValueError):
            source.prefixes(which, lengths)
    with pytest.raises(ValueError, match="empty"):
        features(source.prefixes([], []))
