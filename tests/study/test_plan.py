"""Trial plan: seeded, counterbalanced, independent of cohort size, serialisable."""

from __future__ import annotations

from collections import Counter

import pytest

from autocomplete3d.sim.world import Box
from autocomplete3d.study.plan import (
    StudyConfig,
    TrialSpec,
    attempt_seed,
    make_plan,
    participant_trials,
)


def test_same_seed_same_plan_other_seed_other_plan():
    a, b = make_plan(StudyConfig(seed=3)), make_plan(StudyConfig(seed=3))
    assert [t.to_dict() for t in a.trials] == [t.to_dict() for t in b.trials]
    assert a.pilots == b.pilots
    c = make_plan(StudyConfig(seed=4))
    assert [t.to_dict() for t in a.trials] != [t.to_dict() for t in c.trials]


@pytest.mark.parametrize("n_pilots,n_trials", [(14, 5), (6, 4), (3, 3)])
def test_conditions_counterbalanced(n_pilots, n_trials):
    plan = make_plan(StudyConfig(n_pilots=n_pilots, n_trials=n_trials, seed=1))
    first = Counter(t.order[0] for t in plan.trials)
    assert abs(first["manual"] - first["assisted"]) <= 1
    for i in range(n_pilots):
        mine = [t for t in plan.trials if t.pilot_index == i]
        # within a participant the first condition alternates trial to trial
        assert all(x.order[0] != y.order[0] for x, y in zip(mine, mine[1:], strict=False))


def test_every_pilot_meets_every_shape_and_sizes_in_range():
    cfg = StudyConfig(n_pilots=8, n_trials=5, seed=2)
    plan = make_plan(cfg)
    for i in range(8):
        assert {t.shape.value for t in plan.trials if t.pilot_index == i} == {
            "cylinder", "cone", "box"}
    for t in plan.trials:
        p = t.task.primitive
        assert cfg.height_range_m[0] <= p.height <= cfg.height_range_m[1]
        if isinstance(p, Box):
            for side in (p.size_x, p.size_y):
                assert 2 * cfg.half_size_range_m[0] <= side <= 2 * cfg.half_size_range_m[1]
        assert cfg.standoff_range_m[0] <= t.task.standoff_m <= cfg.standoff_range_m[1]
        assert t.seeds["manual"] == t.seeds["assisted"]  # common random numbers
    apart = make_plan(StudyConfig(n_pilots=2, common_noise=False))
    assert all(t.seeds["manual"] != t.seeds["assisted"] for t in apart.trials)


def test_skill_mix_quota():
    plan = make_plan(StudyConfig(n_pilots=14, skill_mix=(0.5, 0.5, 0.0, 0.0)))
    assert Counter(p.skill.value for p in plan.pilots) == {"novice": 7, "intermediate": 7}


def test_a_participants_trials_do_not_depend_on_cohort_size():
    small = make_plan(StudyConfig(n_pilots=3, n_trials=4, seed=5))
    big = make_plan(StudyConfig(n_pilots=9, n_trials=4, seed=5))
    assert [t.to_dict() for t in small.trials] == [t.to_dict() for t in big.trials[:12]]
    again = participant_trials(StudyConfig(n_trials=4, seed=5), 2)
    assert [t.to_dict() for t in again] == [t.to_dict() for t in small.trials[8:]]


def test_spec_round_trip_and_attempt_seeds():
    spec = make_plan(StudyConfig(n_pilots=2, n_trials=2)).trials[3]
    back = TrialSpec.from_dict(spec.to_dict())
    assert back.to_dict() == spec.to_dict()
    assert back.task.path_length_m() == pytest.approx(spec.task.path_length_m())
    seeds = [attempt_seed(123, k) for k in range(5)]
    assert seeds[0] == 123 and len(set(seeds)) == 5


@pytest.mark.parametrize("bad", [dict(n_pilots=0), dict(seed=-1), dict(skill_mix=(0, 0, 0, 0)),
                                 dict(radius_range_m=(3.0, 1.0)), dict(vehicle="x"),
                                 dict(completion_speed_mps=0.0), dict(threshold=0.2),
                                 dict(threshold=float("nan")), dict(pilot_style="wobbly"),
                                 dict(common_noise="yes"), dict(round_offers=1),
                                 dict(offer_unreliable="no"), dict(scene_axis=None),
                                 dict(scene_centre_m=0.0), dict(scene_centre_m=True),
                                 dict(scene_centre_m="0.1")])
def test_bad_config_refused(bad):
    with pytest.raises(ValueError):
        StudyConfig(**bad)


def test_cohort_style_follows_the_config():
    steady = make_plan(StudyConfig(n_pilots=4, n_trials=1))
    inter = make_plan(StudyConfig(n_pilots=4, n_trials=1, pilot_style="intermittent"))
    assert all(p.intermittent_s == 0.0 for p in steady.pilots)
    assert all(p.intermittent_s > 0.0 and p.perception_error_m > 0.0 for p in inter.pilots)
    # the same people otherwise: style changes only how they correct
    assert [p.skill for p in steady.pilots] == [p.skill for p in inter.pilots]
    assert StudyConfig(threshold=0.85).to_dict()["threshold"] == 0.85
    # shapes sized by style: a weaving pilot's shapes are smaller
    assert (StudyConfig(pilot_style="intermittent").radius_range_m[1]
            < StudyConfig().radius_range_m[0])
