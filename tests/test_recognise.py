"""Recogniser: streaming equals offline, bad samples dropped and counted, abstention."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.changepoints import TurnAngleDetector, turn_track
from autocomplete3d.recognise import (
    Recogniser,
    RecogniserConfig,
    change_points_of,
    classify_whole,
    decision_points,
    first_commit,
    label_from_positions,
    lead_in_cut,
    moving_span,
    recognise,
    recognise_many,
    velocities_from_positions,
)
from autocomplete3d.types import SHAPES, Shape


@pytest.fixture(scope="module")
def flights(sim_flights):
    return sim_flights


@pytest.fixture(scope="module")
def classifier(tiny_classifier):
    return tiny_classifier


def test_streaming_equals_offline(flights, classifier):
    cfg = RecogniserConfig(threshold=0.999)
    for f in flights[:3]:
        rec = Recogniser(classifier, cfg)
        steps = (rec.step(t, v) for t, v in zip(f.t, f.command_world, strict=True))
        streamed = [r for r in steps if r]
        offline = recognise(f.t, f.command_world, classifier, cfg)
        assert [r.index for r in streamed] == [r.index for r in offline.recognitions]
        for a, b in zip(streamed, offline.recognitions, strict=True):
            np.testing.assert_allclose(a.probabilities, b.probabilities, atol=1e-9)
            assert a.label == b.label
        assert offline.change_points == tuple(cp.index for cp in rec.change_points)
        assert len(offline.change_points) >= 2  # one revolution gives decision points
        assert offline.recognitions, "a one-revolution flight must reach a decision"


def test_one_never_committing_run_replays_every_threshold(flights, classifier):
    """The threshold trade-off is measured from one stream at threshold 1: the commit it
    replays for a lower threshold is the one a recogniser with that threshold makes."""
    f = flights[0]
    never = recognise(f.t, f.command_world, classifier, RecogniserConfig(threshold=1.0))
    best = sorted(float(np.max(r.probabilities)) for r in never.recognitions)
    assert len(best) >= 2
    for thr in (best[0], best[len(best) // 2], 0.999):
        real = recognise(f.t, f.command_world, classifier, RecogniserConfig(threshold=thr))
        replay = first_commit(never.recognitions, thr)
        if replay is None:
            assert real.label is None
        else:
            assert real.decided_at == replay.index
            assert real.label == SHAPES[int(np.argmax(replay.probabilities))]
    with pytest.raises(ValueError, match="threshold"):
        first_commit(never.recognitions, 0.2)


def test_probabilities_reported_and_sum_to_one(flights, classifier):
    res = recognise(flights[0].t, flights[0].command_world, classifier)
    for r in res.recognitions:
        assert r.probabilities.shape == (3,)
        assert math.isclose(float(r.probabilities.sum()), 1.0, abs_tol=1e-6)
        assert set(r.as_dict()) == {s.value for s in SHAPES}


def test_threshold_one_abstains_unless_certain(flights, classifier):
    res = recognise(flights[1].t, flights[1].command_world, classifier,
                    RecogniserConfig(threshold=1.0))
    for r in res.recognitions:
        if r.probabilities.max() < 1.0:
            assert r.label is None
    assert res.label is None or res.probabilities.max() >= 1.0


def test_bad_samples_dropped_and_counted(flights, classifier):
    f = flights[2]
    t, v = list(f.t), [np.asarray(x) for x in f.command_world]
    # Insert bad samples at known places: NaN, inf, huge, wrong shape, a repeated time.
    bad = [
        (t[10], np.array([np.nan, 0.0, 0.0])),
        (t[20], np.array([np.inf, 0.0, 0.0])),
        (t[30], np.array([1e6, 0.0, 0.0])),
        (t[40], np.array([1.0, 2.0])),
        (float("nan"), np.array([0.1, 0.1, 0.0])),
    ]
    stream_t, stream_v = [], []
    for i, (ti, vi) in enumerate(zip(t, v, strict=True)):
        stream_t.append(ti)
        stream_v.append(vi)
        if i in (10, 20, 30, 40, 50):
            bt, bv = bad[(i // 10) - 1]
            stream_t.append(bt)  # same time as the previous sample -> also not increasing
            stream_v.append(bv)
    rec = Recogniser(classifier)
    for ti, vi in zip(stream_t, stream_v, strict=True):
        rec.step(ti, vi)  # never raises
    assert rec.dropped == 5
    clean = recognise(f.t, f.command_world, classifier)
    # Same decisions as the clean stream, indices shifted by the dropped samples before them.
    assert len(rec.recognitions) == len(clean.recognitions)
    for a, b in zip(rec.recognitions, clean.recognitions, strict=True):
        shift = sum(1 for k in (10, 20, 30, 40, 50) if k < b.index)
        assert a.index == b.index + shift
        np.testing.assert_allclose(a.probabilities, b.probabilities, atol=1e-9)


def test_zero_and_garbage_samples_never_raise(classifier):
    rec = Recogniser(classifier)
    for i, v in enumerate([[0, 0, 0], "abc", None, [1, 2, 3, 4], [[1, 2, 3]], [0.5, 0, 0]]):
        rec.step(float(i), v)
    assert rec.dropped == 3  # "abc", None and the 4-vector; zero and (1,3) are fine


def test_rearm_keeps_stream_index(flights, classifier):
    f = flights[0]
    rec = Recogniser(classifier)
    half = len(f.t) // 2
    for ti, vi in zip(f.t[:half], f.command_world[:half], strict=True):
        rec.step(ti, vi)
    rec.rearm()
    assert rec.change_points == [] and rec.label is None
    for ti, vi in zip(f.t[half:], f.command_world[half:], strict=True):
        rec.step(ti, vi)
    assert all(cp.index >= half for cp in rec.change_points)


def test_whole_and_positions(flights, classifier):
    f = flights[0]
    p = classify_whole(f.command_world, classifier)
    assert p.shape == (3,) and math.isclose(float(p.sum()), 1.0, abs_tol=1e-6)
    v = velocities_from_positions(f.t, f.position)
    assert v.shape == f.position.shape
    label = label_from_positions(f.t, f.position, classifier, RecogniserConfig(threshold=1 / 3 + 1e-9))
    assert label in SHAPES
    with pytest.raises(ValueError, match="motion"):
        classify_whole(np.zeros((1, 3)), classifier)
    with pytest.raises(ValueError, match="NaN"):
        classify_whole(np.full((5, 3), np.nan), classifier)


def _with_hover(f, seconds: float = 4.0, seed: int = 0):
    """A flight's commands after ``seconds`` of hover (sticks near rest) at its sample rate."""
    rng = np.random.default_rng(seed)
    dt = float(np.median(np.diff(f.t)))
    k = int(seconds / dt)
    t = np.concatenate([f.t[0] - dt * np.arange(k, 0, -1), f.t])
    v = np.vstack([rng.normal(0.0, 0.01, (k, 3)), f.command_world])
    return t, v, k


def test_a_hover_before_the_motion_is_not_part_of_it(flights, classifier):
    cfg = RecogniserConfig(threshold=0.999)
    for f in flights[:2]:
        t, v, k = _with_hover(f)
        alone = recognise(f.t, f.command_world, classifier, cfg)
        for got in (recognise(t, v, classifier, cfg), recognise_many([(t, v)], classifier, cfg)[0]):
            assert got.change_points == tuple(i + k for i in alone.change_points)
            assert [r.index for r in got.recognitions] == [r.index + k for r in alone.recognitions]
            assert got.label == alone.label and got.dropped == 0
            for a, b in zip(got.recognitions, alone.recognitions, strict=True):
                np.testing.assert_allclose(a.probabilities, b.probabilities, atol=1e-9)
        np.testing.assert_allclose(classify_whole(v, classifier, t=t),
                                   classify_whole(f.command_world, classifier, t=f.t), atol=1e-9)
        # Without the rule the hover is part of the motion, and the classifier sees it.
        off = recognise(t, v, classifier, RecogniserConfig(threshold=0.999, idle_speed_mps=0.0))
        assert off.recognitions and not np.allclose(
            off.recognitions[0].probabilities, alone.recognitions[0].probabilities, atol=1e-6)


def _with_approach(f, seconds: float = 4.0):
    """A flight's commands after ``seconds`` of straight flight along its first command (the
    flight to the object before circling it)."""
    dt = float(np.median(np.diff(f.t)))
    k = int(seconds / dt)
    t = np.concatenate([f.t[0] - dt * np.arange(k, 0, -1), f.t])
    return t, np.vstack([np.tile(f.command_world[0], (k, 1)), f.command_world]), k


def test_a_straight_lead_in_is_not_classified(flights, classifier):
    cfg = RecogniserConfig(threshold=0.999, classify_from="lead_in")
    for f in flights[:2]:  # a cylinder and a cone: round orbits, turning from the start
        assert lead_in_cut(f.t, turn_track(TurnAngleDetector(), f.t, f.command_world), cfg) is None
        t, v, k = _with_approach(f)
        lead = lead_in_cut(t, turn_track(TurnAngleDetector(), t, v), cfg)
        assert lead is not None
        start, after = lead
        assert t[k] - 3.0 <= t[start] <= t[k] + 1.0 and after > start  # about the orbit's start
        rec = Recogniser(classifier, cfg)
        for ti, vi in zip(t, v, strict=True):
            rec.step(ti, vi)
        assert rec.classified_from == start  # streaming cuts where the arrays do
        # What is classified is the motion from there: the same numbers as classifying it alone.
        got = recognise(t, v, classifier, cfg)
        first = got.recognitions[0]
        alone = classifier.predict_proba([v[start:first.index + 1]])[0]
        np.testing.assert_allclose(first.probabilities, alone, atol=1e-9)
        np.testing.assert_allclose(classify_whole(v, classifier, t=t, config=cfg),
                                   classify_whole(v[start:], classifier, t=t[start:], config=cfg),
                                   atol=1e-9)
        # Without the rule (or with Algorithm 1) the lead-in is classified.
        for off in (RecogniserConfig(threshold=0.999, classify_from="lead_in", lead_in_turn_rad=0.0),
                    RecogniserConfig(threshold=0.999, detector="thesis")):
            rec = Recogniser(classifier, off)
            for ti, vi in zip(t, v, strict=True):
                rec.step(ti, vi)
            assert rec.classified_from == 0 and not off.cuts_lead_in


def test_moving_span():
    v = np.zeros((6, 3))
    assert moving_span(v) == (6, 6)
    assert moving_span(v, 0.0) == (0, 6)
    v[2] = [0.3, 0.0, 0.0]
    v[4] = [0.0, 0.0, -0.05]  # exactly the threshold counts as moving
    assert moving_span(v, 0.05) == (2, 5)


def test_config_validation():
    with pytest.raises(ValueError, match="idle_speed_mps"):
        RecogniserConfig(idle_speed_mps=-0.1)
    with pytest.raises(ValueError, match="idle_speed_mps"):
        RecogniserConfig(idle_speed_mps=float("nan"))
    with pytest.raises(ValueError, match="detector"):
        RecogniserConfig(detector="magic")
    with pytest.raises(ValueError, match="threshold"):
        RecogniserConfig(threshold=0.2)
    with pytest.raises(ValueError, match="min_change_points"):
        RecogniserConfig(min_change_points=0)
    with pytest.raises(ValueError, match="lead_in_turn_rad"):
        RecogniserConfig(lead_in_turn_rad=2.0)
    with pytest.raises(ValueError, match="lead_in_keep_s"):
        RecogniserConfig(lead_in_keep_s=-1.0)


def _with_bad_samples(f, seed: int):
    """A flight's commands with NaN, huge and repeated-time samples inserted."""
    rng = np.random.default_rng(seed)
    t, v = f.t.copy(), f.command_world.copy()
    v[rng.integers(0, len(v), 5)] = np.nan
    v[rng.integers(0, len(v), 2)] = [1e3, 0.0, 0.0]
    k = rng.integers(1, len(v), 4)
    t[k] = t[k - 1]
    return t, v


def _same(a, b) -> None:
    assert (a.label, a.decided_at, a.change_points, a.dropped) == (
        b.label, b.decided_at, b.change_points, b.dropped)
    assert [(r.index, r.t, r.label, r.committed, r.change_points) for r in a.recognitions] == [
        (r.index, r.t, r.label, r.committed, r.change_points) for r in b.recognitions]
    for x, y in zip(a.recognitions, b.recognitions, strict=True):
        np.testing.assert_allclose(x.probabilities, y.probabilities, atol=1e-9)
    if a.probabilities is None:
        assert b.probabilities is None
    else:
        np.testing.assert_allclose(a.probabilities, b.probabilities, atol=1e-9)


@pytest.mark.parametrize(
    "config",
    [RecogniserConfig(), RecogniserConfig(threshold=0.999), RecogniserConfig(threshold=0.5),
     RecogniserConfig(detector="thesis", threshold=0.999),
     RecogniserConfig(decision_interval_s=0.0, threshold=0.999),
     RecogniserConfig(min_change_points=3, decision_interval_s=0.37, threshold=0.999),
     RecogniserConfig(min_change_points=1, lead_in_turn_rad=1.2, threshold=0.999)],
    ids=["default", "never-commits", "commits-early", "thesis", "change-points-only",
         "third-change-point", "lead-in-cut-after-decisions"],
)
def test_recognise_many_equals_streaming(flights, classifier, config):
    streams = [(f.t, f.command_world) for f in flights]
    streams += [_with_bad_samples(f, seed) for seed, f in enumerate(flights[:3])]
    streams += [_with_hover(flights[0])[:2], _with_approach(flights[0])[:2],
                _with_approach(flights[1], 1.0)[:2]]
    many = recognise_many(streams, classifier, config)
    assert len(many) == len(streams)
    for (t, v), fast in zip(streams, many, strict=True):
        _same(recognise(t, v, classifier, config), fast)
        assert change_points_of(t, v, config) == fast.change_points
    assert sum(len(r.recognitions) for r in many) >= len(streams)  # not vacuous
    assert sum(r.dropped for r in many) >= 3 * 5


def test_decision_points_are_the_recognisers(flights, classifier):
    cfg = RecogniserConfig(threshold=1.0, decision_interval_s=0.7)
    f = flights[4]
    res = recognise(f.t, f.command_world, classifier, cfg)
    cps = [int(np.searchsorted(f.t, f.t[i])) for i in res.change_points]
    assert decision_points(f.t, cps, cfg) == [r.index for r in res.recognitions]
    assert decision_points(f.t, cps[:1], cfg) == []  # fewer than min_change_points


def test_recognise_many_rejects_bad_shapes(classifier):
    with pytest.raises(ValueError, match="n, 3"):
        recognise_many([(np.arange(4.0), np.zeros((3, 3)))], classifier)
    assert recognise_many([], classifier) == []


class _Counting:
    """A classifier that records the size of every batch it is given."""

    def __init__(self, classifier) -> None:
        self.classifier = classifier
        self.sizes: list[int] = []

    def predict_proba(self, X):
        self.sizes.append(len(X))
        return self.classifier.predict_proba(X)


@pytest.mark.parametrize(
    "config", [RecogniserConfig(threshold=0.5), RecogniserConfig(threshold=0.999)],
    ids=["commits-early", "never-commits"],
)
def test_recognise_many_batching_does_not_change_results(flights, classifier, config):
    """One decision per log and round, or several per log when few are left (the ones
    after a commit dropped): the same results, in fewer classifier calls."""
    streams = [(f.t, f.command_world) for f in flights]
    one = _Counting(classifier)
    ref = recognise_many(streams, one, config, min_batch=1)
    kept = sum(len(r.recognitions) for r in ref)
    assert len(one.sizes) == max(len(r.recognitions) for r in ref)  # one call per round
    assert sum(one.sizes) == kept  # nothing after a commit
    for min_batch in (4, 10_000):
        many = _Counting(classifier)
        got = recognise_many(streams, many, config, min_batch=min_batch)
        for a, b in zip(ref, got, strict=True):
            _same(a, b)
        assert len(many.sizes) < len(one.sizes)
        assert sum(many.sizes) >= kept
    assert len(many.sizes) == 1  # every decision of every log at once


def test_recognise_many_rejects_bad_min_batch(classifier):
    with pytest.raises(ValueError, match="min_batch"):
        recognise_many([], classifier, min_batch=0)


def test_whole_motions_flown_round_more_than_once(flights, classifier):
    """The network classifies a whole motion's first 1.6 revolutions round its centre; the
    helix evidence all of it."""
    from autocomplete3d.recognise import WHOLE_SWEEP_RAD, sweep_end

    f = flights[0]  # one revolution: the window does not bind
    assert sweep_end(f.t, f.command_world) == len(f.t)
    dt = float(np.median(np.diff(f.t)))
    v = np.vstack([f.command_world] * 3)  # flown round three times
    t = f.t[0] + dt * np.arange(len(v))
    end = sweep_end(t, v)
    assert len(f.t) < end < 2 * len(f.t)
    end_half = sweep_end(t, v, WHOLE_SWEEP_RAD / 2)
    assert end_half < end
    plain = RecogniserConfig(lead_in_turn_rad=0.0)
    np.testing.assert_allclose(classify_whole(v, classifier, t=t, config=plain),
                               classifier.predict_proba([v[:end]])[0], atol=1e-9)
    # without times there is no path to measure the sweep on: the whole motion is classified
    np.testing.assert_allclose(classify_whole(v, classifier), classifier.predict_proba([v])[0],
                               atol=1e-9)
    from autocomplete3d.classify.evidence import geometric_features
    from autocomplete3d.recognise import default_classifier

    shipped = default_classifier()
    expected = shipped.evidence_.probabilities(shipped.predict_proba([v[:end]])[0],
                                               geometric_features(t, v)).reshape(-1)
    np.testing.assert_allclose(classify_whole(v, shipped, t=t, config=plain), expected, atol=1e-9)


# ------------------------------------------------------------------ the orbit's start
def _after(f, kind: str):
    """A flight's commands after an approach ending at its first sample: ``(t, v, k)``."""
    dt = float(np.median(np.diff(f.t)))
    x0 = f.position[0]
    centre = f.task.primitive.pose.position
    out = np.array([x0[0] - centre[0], x0[1] - centre[1], 0.0])
    out /= np.linalg.norm(out)
    speed = 0.8
    climb = np.tile([0.0, 0.0, 1.0], (int(3.0 / dt), 1))
    if kind == "climb":
        extra = climb
    elif kind == "straight":
        u = np.array([out[0] * 0.8 - out[1] * 0.6, out[0] * 0.6 + out[1] * 0.8, 0.0])
        extra = np.tile(-u * speed, (int(8.0 / speed / dt), 1))  # 8 m, 37 deg off the radius
    elif kind == "centre":
        leg = np.tile(out * speed, (int(np.hypot(*(x0[:2] - centre[:2])) / speed / dt), 1))
        extra = np.vstack([climb, leg])
    else:
        raise ValueError(kind)
    k = len(extra)
    t = np.concatenate([f.t[0] - dt * np.arange(k, 0, -1), f.t])
    return t, np.vstack([extra, f.command_world]), k


@pytest.mark.parametrize("classify_from", ["orbit", "orbit_or_lead_in"])
def test_no_decision_before_the_pilot_has_turned_round_one_centre(flights, classifier,
                                                                  classify_from):
    cfg = RecogniserConfig(threshold=1.0, classify_from=classify_from)  # sees every decision
    for f in flights[:3]:
        for kind in ("climb", "straight", "centre"):
            t, v, k = _after(f, kind)
            rec = Recogniser(classifier, cfg)
            decided = []
            for ti, vi in zip(t, v, strict=True):
                r = rec.step(ti, vi)
                if r is not None:
                    assert rec.orbit.turned_round_rad >= cfg.min_orbit_turn_rad
                    # the orbit, not the approach (or later, after a straight lead-in)
                    if classify_from == "orbit":
                        assert rec.classified_from == rec.orbit.start
                    else:
                        assert rec.classified_from >= rec.orbit.start
                    assert rec.classified_from_index == rec.classified_from  # no idle, no drops
                    alone = classifier.predict_proba([v[rec.classified_from:r.index + 1]])[0]
                    np.testing.assert_allclose(r.probabilities, alone, atol=1e-9)
                    decided.append(r.index)
            assert decided, f"{kind}: no decision on a whole orbit"
            # without the rule the first decision comes no later
            free = recognise(t, v, classifier, RecogniserConfig(
                threshold=1.0, classify_from=classify_from, min_orbit_turn_rad=0.0))
            assert free.recognitions and free.recognitions[0].index <= decided[0]


@pytest.mark.parametrize(
    "config",
    [RecogniserConfig(threshold=0.999), RecogniserConfig(),
     RecogniserConfig(threshold=0.999, classify_from="orbit"),
     RecogniserConfig(threshold=0.999, decision_interval_s=0.0),
     RecogniserConfig(threshold=0.999, min_orbit_turn_rad=math.radians(200.0)),
     RecogniserConfig(threshold=0.999, min_orbit_turn_rad=0.0),
     RecogniserConfig(threshold=0.999, orbit_settle_s=0.0),
     RecogniserConfig(threshold=0.999, orbit_settle_s=4.0)],
    ids=["never-commits", "default", "orbit-only", "change-points-only", "late-gate",
         "no-gate", "no-settle", "long-settle"],
)
def test_recognise_many_equals_streaming_after_approaches(flights, classifier, config):
    streams = [_after(f, kind)[:2] for f in flights[:4] for kind in ("climb", "straight", "centre")]
    streams += [_with_hover(flights[1])[:2], _with_approach(flights[2])[:2]]
    many = recognise_many(streams, classifier, config)
    for (t, v), fast in zip(streams, many, strict=True):
        _same(recognise(t, v, classifier, config), fast)
    assert sum(len(r.recognitions) for r in many) >= len(streams)  # not vacuous


def test_a_whole_motion_is_classified_from_the_orbit(flights, classifier):
    from autocomplete3d.recognise import classified_start

    for f in flights[:2]:
        assert classified_start(f.t, f.command_world) == 0  # flown from the orbit
        t, v, k = _after(f, "centre")
        start = classified_start(t, v)
        assert abs(t[start] - t[k]) <= 1.0
        np.testing.assert_allclose(classify_whole(v, classifier, t=t),
                                   classify_whole(v[start:], classifier, t=t[start:]), atol=1e-9)


def test_the_classified_part_in_stream_indices(flights, classifier):
    t, v, k = _after(flights[0], "straight")
    hover = 40
    t = np.concatenate([t[0] - (t[1] - t[0]) * np.arange(hover, 0, -1), t])
    v = np.vstack([np.zeros((hover, 3)), v])  # idle sticks first: not part of the motion
    rec = Recogniser(classifier)
    assert rec.classified_from_index is None
    for ti, vi in zip(t, v, strict=True):
        rec.step(ti, vi)
    assert rec.classified_from_index == rec.classified_from + hover
    assert abs(t[rec.classified_from_index] - t[k + hover]) <= 1.0


def test_no_decision_while_the_orbit_start_is_being_revised(flights, classifier):
    """Every decision comes when the orbit's start estimate has held for orbit_settle_s:
    the estimates of that window, streamed, all lie within ORBIT_START_TOL_S of the current
    one; without the rule the first decision comes no later."""
    from autocomplete3d.recognise import ORBIT_START_TOL_S

    cfg = RecogniserConfig(threshold=1.0)  # sees every decision
    for f in flights[:4]:
        for kind in ("climb", "straight", "centre"):
            t, v, _ = _after(f, kind)
            rec = Recogniser(classifier, cfg)
            starts: list[tuple[float, int | None]] = []
            first = None
            for ti, vi in zip(t, v, strict=True):
                r = rec.step(ti, vi)
                starts.append((float(ti), rec.orbit.start))
                if r is not None:
                    first = r.index if first is None else first
                    tt = rec.samples[0]
                    window = [st for tj, st in starts if tj >= ti - cfg.orbit_settle_s]
                    assert all(st is not None and abs(tt[st] - tt[rec.orbit.start])
                               <= ORBIT_START_TOL_S for st in window)
            free = recognise(t, v, classifier, RecogniserConfig(threshold=1.0,
                                                                orbit_settle_s=0.0))
            assert first is not None and free.recognitions[0].index <= first


def test_a_circle_flown_after_a_take_off_at_its_centre_is_not_called_a_box(classifier):
    """As a PX4 offboard mission flies it (10 Hz log): climb 2.5 m at the circle's centre,
    fly 3 m straight out, then circle at 0.3 rad/s: the streaming recogniser (and its batch
    form, the same) calls it a cylinder or abstains, never a box."""
    dt, omega, r = 0.1, 0.3, 3.0
    climb = np.tile([0.0, 0.0, 0.8], (int(2.5 / 0.8 / dt), 1))
    out = np.tile([1.0, 0.0, 0.0], (int(3.0 / dt), 1))
    a = -omega * dt * np.arange(int(math.radians(350) / omega / dt))  # clockwise
    circle = np.column_stack([r * omega * np.sin(a), -r * omega * np.cos(a), 0 * a])
    v = np.vstack([climb, out, circle])
    v = v + np.random.default_rng(0).normal(scale=0.02, size=v.shape)
    t = dt * np.arange(len(v))
    for cfg in (RecogniserConfig(), RecogniserConfig(threshold=0.999)):
        res = recognise(t, v, classifier, cfg)
        assert res.label in (None, Shape.CYLINDER), res.label
        _same(res, recognise_many([(t, v)], classifier, cfg)[0])


def test_recogniser_config_checks_the_orbit_settings():
    with pytest.raises(ValueError, match="orbit_settle_s"):
        RecogniserConfig(orbit_settle_s=-1.0)
    with pytest.raises(ValueError, match="classify_from"):
        RecogniserConfig(classify_from="somewhere")
    with pytest.raises(ValueError, match="min_orbit_turn_rad"):
        RecogniserConfig(min_orbit_turn_rad=-1.0)
    with pytest.raises(ValueError, match="segment"):
        RecogniserConfig(segment={"knot_interval_s": 1.0})
    assert not RecogniserConfig(detector="thesis").segments_orbit  # Algorithm 1 as before
    assert not RecogniserConfig(classify_from="lead_in").segments_orbit
