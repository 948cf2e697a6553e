"""One trial flown both ways by a simulated pilot; collisions restart with a fresh seed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import autocomplete3d.sim.runner as runner
from autocomplete3d.metrics import path_length_m
from autocomplete3d.study.plan import StudyConfig, attempt_seed, make_plan
from autocomplete3d.study.trials import run_trial

#: Small shapes: short orbits keep the flights quick.
SMALL = dict(radius_range_m=(1.4, 1.6), cone_radius_range_m=(2.0, 2.4),
             half_size_range_m=(1.1, 1.3), height_range_m=(3.5, 4.0),
             standoff_range_m=(1.8, 2.0))


@pytest.fixture(scope="module")
def small_plan():
    return make_plan(StudyConfig(n_pilots=1, n_trials=2, seed=4, **SMALL))


@pytest.fixture(scope="module")
def trial(small_plan, tiny_classifier):
    spec = small_plan.trials[0]
    return run_trial(spec, small_plan.pilot(spec), small_plan.config, tiny_classifier)


def test_both_conditions_in_the_planned_order(trial):
    spec = trial.spec
    assert [r.condition for r in trial.records] == list(spec.order)
    assert [r.position for r in trial.records] == [1, 2]
    for r in trial.records:
        assert r.completed  # after restarts if it collided
        assert r.shape == spec.shape.value and r.pilot_id == spec.pilot_id
        assert r.intended_length_m == pytest.approx(spec.task.path_length_m())
        assert 0.7 * r.intended_length_m < r.distance_m < 2.0 * r.intended_length_m
        # one revolution turns at least about 2 pi, and the floor is recorded
        assert r.smoothness_rad > 0.9 * 2 * math.pi
        assert r.intended_turning_rad == pytest.approx(2 * math.pi, rel=0.1)
        assert r.min_clearance_m is not None and r.min_clearance_m > 0.0
        assert r.seed == attempt_seed(spec.seeds[r.condition], r.collisions)
    man = trial.record("manual")
    assert man.suggested is None and man.accepted is None
    ass = trial.record("assisted")
    assert isinstance(ass.accepted, bool)
    assert ass.suggestion_right is None or ass.suggestion_right == (ass.suggested
                                                                    == spec.shape.value)


def test_paths_are_the_measured_flights(trial):
    for r in trial.records:
        p = trial.paths[r.condition]
        assert p.t[0] == 0.0 and p.t[-1] == pytest.approx(r.time_s)
        # the stored path is decimated: a little shorter than the flown one, never longer
        assert 0.95 * r.distance_m <= path_length_m(p.position) <= r.distance_m + 1e-9
    man = trial.paths["manual"]
    assert not man.autopilot.any()
    assert np.all(np.diff(man.t) > 0)


def test_collision_is_counted_and_the_flight_restarted(small_plan, tiny_classifier, monkeypatch):
    spec = small_plan.trials[1]
    real_fly = runner.fly
    seeds = []

    def fly_first_collides(task, pilot, **kw):
        f = real_fly(task, pilot, **kw)
        seeds.append(kw["seed"])
        if len(seeds) == 1:  # the first attempt ends in a collision
            return dataclasses.replace(f, collided=True, completed=False)
        return f

    monkeypatch.setattr(runner, "fly", fly_first_collides)
    cfg = dataclasses.replace(small_plan.config, max_attempts=3)
    # A steady pilot, so that only the forced collision restarts a flight.
    pilot = dataclasses.replace(small_plan.pilot(spec), intermittent_s=0.0)
    res = run_trial(spec, pilot, cfg, tiny_classifier)
    man = res.record("manual")
    assert seeds == [spec.seeds["manual"], attempt_seed(spec.seeds["manual"], 1)]
    assert man.collisions == 1 and man.completed and man.seed == seeds[1]
    assert res.record("assisted").collisions == 0


def test_common_noise_conditions_are_identical_until_the_assistant_steps_in(tiny_classifier):
    """With the same flight seed (the default), a trial the assistant never takes over is
    flown the same way in both conditions: the comparison measures the assistant alone."""
    plan = make_plan(StudyConfig(n_pilots=1, n_trials=1, seed=4, threshold=1.0, **SMALL))
    spec = plan.trials[0]
    res = run_trial(spec, plan.pilot(spec), plan.config, tiny_classifier)
    man, ass = res.record("manual"), res.record("assisted")
    assert not ass.accepted
    for key in ("time_s", "distance_m", "smoothness_rad", "collisions"):
        assert getattr(man, key) == getattr(ass, key), key


def test_flown_completion_error_on_hand_made_paths(small_plan):
    from autocomplete3d.study.trials import flown_completion_error

    task = small_plan.trials[0].task
    phi = np.linspace(0.0, task.total_angle_rad, 400)
    path = task.intended_path(phi)
    auto = phi > 0.5 * task.total_angle_rad
    assert flown_completion_error(task, path, auto) == pytest.approx(0.0, abs=0.01)
    # The autopilot half pushed out 10 % of the orbit radius: an error of about 0.1.
    local = task.primitive.pose.local_from_world(path)
    radius = float(np.mean(np.hypot(local[:, 0], local[:, 1])))
    out = local.copy()
    out[:, :2] *= 1.0 + 0.1 * radius / np.hypot(local[:, 0], local[:, 1])[:, None]
    pushed = np.where(auto[:, None], task.primitive.pose.world_from_local(out), path)
    assert flown_completion_error(task, pushed, auto) == pytest.approx(0.1, abs=0.02)
    assert flown_completion_error(task, path, np.zeros(len(path), bool)) is None


def test_orbit_span_error_measures_only_the_span(small_plan):
    from autocomplete3d.study.trials import autopilot_span, orbit_span_error

    task = small_plan.trials[0].task
    phi = np.linspace(0.0, task.total_angle_rad, 400)
    path = task.intended_path(phi)
    auto = phi > 0.5 * task.total_angle_rad
    span = autopilot_span(task, path, auto)
    assert span is not None and span[0] == pytest.approx(float(np.min(phi[auto])), abs=0.02)
    assert autopilot_span(task, path, np.zeros(len(path), bool)) is None
    # A manual flight 10 % of the radius out in the span's half only, far off in the other
    # half (which the span leaves out): an error of about 0.1.
    local = task.primitive.pose.local_from_world(path)
    radius = float(np.mean(np.hypot(local[:, 0], local[:, 1])))
    r = np.hypot(local[:, 0], local[:, 1])[:, None]
    out = local.copy()
    out[:, :2] *= np.where(auto[:, None], 1.0 + 0.1 * radius / r, 1.0 + 0.5 * radius / r)
    manual = task.primitive.pose.world_from_local(out)
    assert orbit_span_error(task, manual, span) == pytest.approx(0.1, abs=0.02)
    assert orbit_span_error(task, path, span) == pytest.approx(0.0, abs=0.01)
    assert orbit_span_error(task, path[:1], span) is None


def test_assisted_record_carries_its_completion_error(trial):
    rec = {r.condition: r for r in trial.records}
    assert rec["manual"].completion_error is None
    a = rec["assisted"]
    assert rec["manual"].pilot_span_error is None
    if a.accepted:
        assert a.completion_error is not None and 0.0 <= a.completion_error < 1.0
        assert a.pilot_span_error is not None and 0.0 <= a.pilot_span_error < 1.0
    else:
        assert a.completion_error is None and a.pilot_span_error is None


@pytest.mark.parametrize("offer", [False, True])
def test_the_assistant_flies_with_the_studys_offer_settings(small_plan, tiny_classifier,
                                                             monkeypatch, offer):
    import autocomplete3d.sim.assisted as assisted

    real, seen = assisted.fly_assisted, []

    def spy(*args, **kw):
        seen.append(kw["config"])
        return real(*args, **kw)

    monkeypatch.setattr(assisted, "fly_assisted", spy)
    cfg = dataclasses.replace(small_plan.config, offer_unreliable=offer, round_offers=not offer,
                              scene_axis=not offer, scene_centre_m=0.2)
    spec = small_plan.trials[0]
    rec = run_trial(spec, small_plan.pilot(spec), cfg, tiny_classifier).record("assisted")
    assert seen and all(c.offer_unreliable is offer and c.offer_round is not offer for c in seen)
    assert all((c.scene_axis_prior_rad is None) is offer for c in seen)
    # without the scene's axis the assistant knows nothing of its geometry: no centre either
    assert all(c.scene_centre_prior_m == (None if offer else 0.2) for c in seen)
    assert cfg.to_dict()["scene_centre_m"] == 0.2
    assert rec.completed


def test_an_explicit_assistant_config_replaces_the_studys(small_plan, tiny_classifier,
                                                          monkeypatch):
    import autocomplete3d.sim.assisted as assisted
    from autocomplete3d.assistant import AssistantConfig

    real, seen = assisted.fly_assisted, []
    monkeypatch.setattr(assisted, "fly_assisted",
                        lambda *a, **kw: seen.append(kw["config"]) or real(*a, **kw))
    mine = AssistantConfig(revolutions=1.0, min_completion_rev=0.3)
    spec = small_plan.trials[0]
    run_trial(spec, small_plan.pilot(spec), small_plan.config, tiny_classifier, mine)
    assert seen and all(c is mine for c in seen)
