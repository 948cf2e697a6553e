"""Golden-index tests of the change-point detectors (Algorithm 1 and the turn-angle one)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.changepoints import (
    DETECTORS,
    ChangePoint,
    DotProductDetector,
    TurnAngleDetector,
    accept_sample,
    accepted_mask,
    detect,
    detect_turns,
    turn_track,
)

DT = 0.05  # s, 20 Hz


def times(n: int) -> np.ndarray:
    return np.arange(n) * DT


def square(leg: int = 40, legs: int = 8, climb: float = 0.0) -> np.ndarray:
    """Counter-clockwise square at 1 m/s: +x, +y, -x, -y, ...; corner k at index k * leg."""
    dirs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    return np.array([[*dirs[i % 4], climb] for i in range(legs) for _ in range(leg)])


def circle(n: int = 400, period_s: float = 10.0, climb: float = 0.0, sense: float = 1.0):
    """Circle at 1 m/s horizontal speed; returns (v, heading change since start, rad)."""
    th = sense * 2 * math.pi / period_s * times(n)
    v = np.stack([-np.sin(th), np.cos(th), np.full(n, climb)], axis=1)
    return v, th


def indices(cps: list[ChangePoint]) -> list[int]:
    return [c.index for c in cps]


def spiky_straight(seed: int, n: int = 400, bursts=(100, 250), burst_len: int = 7):
    """Straight flight along +x with stick jitter and short bursts of reversed commands."""
    rng = np.random.default_rng(seed)
    v = np.tile([1.0, 0.0, 0.0], (n, 1)) + rng.normal(0.0, 0.1, (n, 3))
    for s in bursts:
        v[s : s + burst_len] = [-1.0, 0.0, 0.0] + rng.normal(0.0, 0.1, (burst_len, 3))
    return v


# ---------------------------------------------------------------- Algorithm 1 (thesis)


def test_thesis_fires_at_sixth_consecutive_negative():
    v = np.array([[1.0, 0.0, 0.0]] * 10 + [[-1.0, 0.0, 0.0]] * 10)
    cps = detect(DotProductDetector(), times(20), v)
    assert indices(cps) == [15]  # negatives start at 10; k > 5 at the 6th one
    np.testing.assert_array_equal(cps[0].velocity, [-1.0, 0.0, 0.0])
    assert cps[0].t == pytest.approx(15 * DT)


def test_thesis_consecutive_setting():
    v = np.array([[1.0, 0.0, 0.0]] * 10 + [[-1.0, 0.0, 0.0]] * 10)
    assert indices(detect(DotProductDetector(consecutive=2), times(20), v)) == [12]
    assert indices(detect(DotProductDetector(consecutive=0), times(20), v)) == [10]


def test_thesis_box_fires_only_on_every_second_corner():
    # Pinned behaviour of Algorithm 1: at a 90 degree corner the dot product is exactly 0,
    # so the first corner (index 40) does not fire; the opposite leg (from 80) fires at its
    # 6th sample, then the reference is -x and the next fire is on the +x leg, and so on.
    cps = detect(DotProductDetector(), times(320), square())
    assert indices(cps) == [85, 165, 245]


def test_thesis_circle_and_climb():
    # 200 samples per revolution, 1.8 degrees per sample: the first negative product is at
    # index 51 (> 90 degrees), the fire 5 samples later; then every 56 samples.
    v, _ = circle()
    assert indices(detect(DotProductDetector(), times(400), v)) == [
        56,
        112,
        168,
        224,
        280,
        336,
        392,
    ]
    # A climb c adds c^2 to each product: with c = 0.5 it needs cos < -0.25 (> 104.5 deg).
    v, _ = circle(climb=0.5)
    first = indices(detect(DotProductDetector(), times(400), v))[0]
    assert first == math.floor(math.degrees(math.acos(-0.25)) / 1.8) + 1 + 5
    # With climb speed >= horizontal speed no product is ever negative: no change point.
    v, _ = circle(climb=1.0)
    assert detect(DotProductDetector(), times(400), v) == []


def test_thesis_literal_pseudocode_counts_isolated_negatives():
    # Alternating opposite and aligned samples: never 6 consecutive negatives, but the
    # printed pseudo-code never resets k on a positive product, so it fires at the 6th.
    v = np.array([[1.0, 0.0, 0.0]] + [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]] * 10)
    assert detect(DotProductDetector(), times(21), v) == []
    assert indices(detect(DotProductDetector(reset_on_positive=False), times(21), v)) == [11]


def test_thesis_min_speed_ignores_released_stick():
    still = [[0.0, 0.0, 0.0]] * 3
    v = np.array(
        still + [[1.0, 0.0, 0.0]] * 5 + [[-1.0, 0.0, 0.0]] * 3 + still + [[-1.0, 0.0, 0.0]] * 3
    )
    # Default: zero samples give products of 0 and break the run; the first nonzero sample
    # (index 3) is the reference.
    assert detect(DotProductDetector(), times(len(v)), v) == []
    # Ignoring slow samples keeps the run across the pause: fires at the 6th negative.
    assert indices(detect(DotProductDetector(min_speed_mps=0.1), times(len(v)), v)) == [16]


# ---------------------------------------------------------------- turn-angle detector


def test_turn_fires_at_every_box_corner_with_bounded_delay():
    leg = 40
    cps = detect(TurnAngleDetector(), times(8 * leg), square(leg))
    true_corners = [k * leg for k in range(1, 8)]
    assert len(cps) == len(true_corners)
    delays_s = [(c.index - k) * DT for c, k in zip(cps, true_corners, strict=True)]
    assert all(0.0 < d <= 0.6 for d in delays_s), delays_s


@pytest.mark.parametrize("climb", [0.0, 0.5, 1.0, 2.0, -1.0])
def test_turn_fires_every_quarter_of_a_circle_whatever_the_climb(climb):
    v, th = circle(n=420, climb=climb)
    cps = detect(TurnAngleDetector(), times(420), v)
    quarters = int(th[-1] // (math.pi / 2))
    assert quarters == 8
    assert len(cps) == quarters
    for k, c in enumerate(cps, start=1):
        true_index = int(np.argmax(th >= k * math.pi / 2))
        assert abs(c.index - true_index) * DT <= 0.5


def test_turn_box_corners_fire_whatever_the_climb():
    ref = indices(detect(TurnAngleDetector(), times(320), square()))
    for climb in (0.5, 1.5, -1.0):
        assert indices(detect(TurnAngleDetector(), times(320), square(climb=climb))) == ref


def test_turn_second_change_point_near_half_orbit():
    # Circle: the 2nd change point comes at about 180 degrees of orbit.
    v, th = circle()
    cps = detect(TurnAngleDetector(), times(400), v)
    assert 150.0 <= math.degrees(th[cps[1].index]) <= 200.0


def test_turned_rad_tracks_signed_heading_change():
    for sense in (1.0, -1.0):
        v, th = circle(n=420, sense=sense)
        d = TurnAngleDetector()
        cps = detect(d, times(420), v)
        # Turning is counted from the first heading, after the 0.5 s (10 sample) warm-up;
        # the EMA lags the true heading by about omega * tau = 11 degrees.
        assert d.turned_rad == pytest.approx(th[-1] - th[10], abs=math.radians(15))
        assert len(cps) == 8


def test_turn_counts_corner_across_a_stop():
    # The pilot releases the stick for 1 s at each corner; the turn is counted on resuming.
    leg, pause = 40, 20
    dirs = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)]
    rows, corners = [], []
    for i in range(6):
        if i:
            rows += [(0.0, 0.0, 0.0)] * pause
            corners.append(len(rows))
        rows += [dirs[i % 4]] * leg
    cps = detect(TurnAngleDetector(), times(len(rows)), np.array(rows))
    assert len(cps) == len(corners)
    assert all(0 <= c.index - k <= 12 for c, k in zip(cps, corners, strict=True))


def test_turn_with_tilted_axis():
    # A circle in a plane tilted 60 degrees, with a climb along its own axis.
    tilt = math.radians(60.0)
    rot = np.array(
        [[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]]
    )
    v, _ = circle(n=420, climb=0.8)
    vw = v @ rot.T
    ref = indices(detect(TurnAngleDetector(), times(420), v))
    assert len(ref) == 8
    assert indices(detect(TurnAngleDetector(axis=rot[:, 2]), times(420), vw)) == ref


@pytest.mark.parametrize("seed", range(5))
def test_noise_bursts_fire_thesis_but_not_turn(seed):
    v = spiky_straight(seed)
    thesis = detect(DotProductDetector(), times(len(v)), v)
    assert len(thesis) >= 2  # each reversed burst is >= 6 consecutive negative products
    d = TurnAngleDetector()
    assert detect(d, times(len(v)), v) == []
    assert abs(d.turned_rad) < math.radians(30)


@pytest.mark.parametrize("seed", range(10))
def test_jittery_straight_flight_fires_literal_pseudocode_but_not_turn(seed):
    rng = np.random.default_rng(seed)
    v = np.tile([0.3, 0.0, 0.0], (600, 1)) + rng.normal(0.0, 0.15, (600, 3))
    assert len(detect(DotProductDetector(reset_on_positive=False), times(600), v)) >= 3
    assert detect(TurnAngleDetector(), times(600), v) == []


def test_turn_noisy_square_still_one_per_corner():
    rng = np.random.default_rng(7)
    v = square() + rng.normal(0.0, 0.15, (320, 3))
    cps = detect(TurnAngleDetector(), times(320), v)
    assert len(cps) == 7
    assert all(0 < c.index - 40 * k <= 14 for k, c in enumerate(cps, start=1))


# ---------------------------------------------------------------- shared contract


BAD_SAMPLES = [
    [np.nan, 0.0, 0.0],
    [np.inf, 0.0, 0.0],
    [1e6, 0.0, 0.0],
    [1.0, 0.0],
    [[1.0, 0.0, 0.0]],
    "fast",
    None,
]


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_bad_samples_dropped_counted_and_indexed(name):
    cls = DETECTORS[name]
    v = square() if name == "turn" else np.array([[1.0, 0.0, 0.0]] * 10 + [[-1.0, 0.0, 0.0]] * 10)
    t = times(len(v))
    clean = indices(detect(cls(), t, v))
    assert clean
    # Insert every kind of bad sample (and a repeated time) right after sample 5.
    d = cls()
    insert_at = 5
    for i in range(len(v)):
        d.step(t[i], v[i])
        if i == insert_at:
            for bad in BAD_SAMPLES:
                d.step(t[i] + 0.001, bad)
            d.step(t[i], v[i])  # time not increasing
            d.step(math.nan, v[i])
    n_bad = len(BAD_SAMPLES) + 2
    assert d.dropped == n_bad
    assert d.n_seen == len(v) + n_bad
    shifted = [k + n_bad if k > insert_at else k for k in clean]
    assert indices(d.change_points) == shifted


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_streaming_equals_offline_and_reset(name):
    rng = np.random.default_rng(3)
    v, _ = circle(climb=0.3)
    v = v + rng.normal(0.0, 0.2, v.shape)
    v[rng.integers(0, len(v), 10)] = np.nan
    t = times(len(v))
    det = DETECTORS[name]()
    streamed = [cp for ti, vi in zip(t, v, strict=True) if (cp := det.step(ti, vi)) is not None]
    assert streamed == det.change_points
    assert det.dropped == int(np.isnan(v[:, 0]).sum())
    offline = detect(det, t, v)  # resets the same object first
    assert offline == streamed
    assert detect(DETECTORS[name](), t, v) == streamed
    assert streamed  # the comparison is not vacuous


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_detector_contract(name):
    det = DETECTORS[name]()
    assert det.step(0.0, [1.0, 0.0, 0.0]) is None
    assert det.dropped == 0 and det.change_points == [] and det.n_seen == 1
    det.step(0.05, [np.nan, 0, 0])
    det.reset()
    assert det.dropped == 0 and det.n_seen == 0


def test_change_point_value_validation():
    cp = ChangePoint(index=3, t=0.15, velocity=[1.0, 2.0, 3.0])
    assert cp.velocity.shape == (3,) and not cp.velocity.flags.writeable
    assert cp == ChangePoint(3, 0.15, np.array([1.0, 2.0, 3.0]))
    assert hash(cp) == hash(ChangePoint(3, 0.15, np.array([1.0, 2.0, 3.0])))
    for kwargs, match in [
        (dict(index=-1, t=0.0, velocity=[0, 0, 0]), "index"),
        (dict(index=1.5, t=0.0, velocity=[0, 0, 0]), "index"),
        (dict(index=0, t=math.nan, velocity=[0, 0, 0]), "t must"),
        (dict(index=0, t=0.0, velocity=[0, 0]), "velocity"),
        (dict(index=0, t=0.0, velocity=[0, np.inf, 0]), "velocity"),
    ]:
        with pytest.raises(ValueError, match=match):
            ChangePoint(**kwargs)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: DotProductDetector(consecutive=-1), "consecutive"),
        (lambda: DotProductDetector(consecutive=2.5), "consecutive"),
        (lambda: DotProductDetector(min_speed_mps=-1.0), "min_speed_mps"),
        (lambda: TurnAngleDetector(angle_rad=0.0), "angle_rad"),
        (lambda: TurnAngleDetector(tolerance_rad=2.0), "tolerance_rad"),
        (lambda: TurnAngleDetector(median_samples=4), "median_samples"),
        (lambda: TurnAngleDetector(smoothing_s=math.nan), "smoothing_s"),
        (lambda: TurnAngleDetector(axis=(0.0, 0.0, 0.0)), "axis"),
        (lambda: TurnAngleDetector(min_speed_fraction=1.0), "min_speed_fraction"),
        (lambda: TurnAngleDetector(max_step_rad=4.0), "max_step_rad"),
    ],
)
def test_bad_settings_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_detect_validates_shapes():
    with pytest.raises(ValueError, match="v must be"):
        detect(DotProductDetector(), times(4), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="samples"):
        detect(DotProductDetector(), times(3), np.zeros((4, 3)))


# ---------------------------------------------------------------- array forms


def _bad_stream(seed: int):
    """A noisy climbing circle with NaN, huge, repeated-time and backwards-time samples."""
    rng = np.random.default_rng(seed)
    v, _ = circle(n=500, climb=0.3 * seed)
    v = v + rng.normal(0.0, 0.2, v.shape)
    t = times(len(v)) + rng.uniform(0.0, 0.02, len(v))  # jittered sample times
    v[rng.integers(0, len(v), 8)] = np.nan
    v[rng.integers(0, len(v), 3)] = [500.0, 0.0, 0.0]
    k = rng.integers(1, len(v), 6)
    t[k] = t[k - 1]  # repeated time
    t[k[:2] + 1] = t[k[:2] + 1] - 1.0  # backwards in time
    t[rng.integers(0, len(v), 2)] = np.nan
    return t, v


@pytest.mark.parametrize("seed", range(4))
def test_accepted_mask_is_the_streaming_rule(seed):
    t, v = _bad_stream(seed)
    last, kept = -math.inf, []
    for ti, vi in zip(t, v, strict=True):
        sample = accept_sample(ti, vi, last, 100.0)
        kept.append(sample is not None)
        if sample is not None:
            last = sample[0]
    mask = accepted_mask(t, v, 100.0)
    assert mask.tolist() == kept
    assert 0 < (~mask).sum() < len(t)  # some dropped, not all


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(
    "settings",
    [{}, {"smoothing_s": 0.0}, {"median_samples": 1}, {"median_samples": 7, "warmup_s": 0.0},
     {"axis": (0.3, 0.0, 1.0), "min_interval_s": 2.0}],
)
def test_detect_turns_equals_streaming(seed, settings):
    t, v = _bad_stream(seed)
    keep = accepted_mask(t, v)
    ta, va = t[keep], v[keep]
    streamed = detect(TurnAngleDetector(**settings), ta, va)
    assert len(streamed) >= 3  # the comparison is not vacuous
    assert detect_turns(TurnAngleDetector(**settings), ta, va) == streamed


@pytest.mark.parametrize("seed", range(3))
def test_turn_track_is_the_streamed_turn(seed):
    """The array form's turn so far is what the streaming detector holds (up to rounding:
    the heading's products are summed in another order), where it holds it."""
    t, v = _bad_stream(seed)
    keep = accepted_mask(t, v)
    ta, va = t[keep], v[keep]
    d = TurnAngleDetector()
    held = []
    for ti, vi in zip(ta, va, strict=True):
        d.step(ti, vi)
        held.append(d.turned_rad)
    track = turn_track(TurnAngleDetector(), ta, va)
    assert len(track.pos) > 100 and track.first >= 0
    held = np.array(held)
    np.testing.assert_allclose(track.turned, held[track.pos], rtol=0, atol=1e-12)
    changed = np.flatnonzero(np.diff(held, prepend=0.0) != 0.0)  # where the turn counted
    assert set(changed.tolist()) <= set(track.pos.tolist())
    assert turn_track(TurnAngleDetector(), ta[:1], va[:1]).first == -1


def test_detect_turns_on_golden_shapes_and_short_input():
    d = TurnAngleDetector()
    v = square()
    assert indices(detect_turns(d, times(len(v)), v)) == indices(detect(d, times(len(v)), v))
    assert detect_turns(d, np.empty(0), np.empty((0, 3))) == []
    assert detect_turns(d, times(3), v[:3]) == []
    with pytest.raises(ValueError, match="n, 3"):
        detect_turns(d, times(3), v[:2])
