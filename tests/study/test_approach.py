"""Studies whose pilots fly to the object first: the approach share in the plan, the same
approach in both conditions, the orbit part measured beside the whole flight, and a study
without approaches unchanged."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from autocomplete3d.cli import main
from autocomplete3d.sim.operators.approach import APPROACH_KINDS, ApproachKind
from autocomplete3d.study.plan import StudyConfig, TrialApproach, TrialSpec, make_plan
from autocomplete3d.study.report import analyse, read_trials_csv, render_markdown, write_trials_csv
from autocomplete3d.study.trials import APPROACH_COLUMNS, FlightRecord, run_trial

#: Small shapes: short orbits keep the flights quick.
SMALL = dict(radius_range_m=(1.4, 1.6), cone_radius_range_m=(2.0, 2.4),
             half_size_range_m=(1.1, 1.3), height_range_m=(3.5, 4.0),
             standoff_range_m=(1.8, 2.0))

#: The columns of trials.csv of a study without approaches (as they were before approaches).
BASE_COLUMNS = ("pilot_id,skill,trial,shape,condition,position,time_s,distance_m,"
                "smoothness_rad,min_clearance_m,collisions,completed,suggested,"
                "suggestion_right,accepted,accept_time_s,hand_fraction,intended_length_m,"
                "intended_turning_rad,size_m,height_m,seed,completion_error,pilot_span_error")


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan, math.inf, True, "half"])
def test_approach_share_outside_zero_to_one_is_refused(bad):
    with pytest.raises(ValueError, match="approach_share"):
        StudyConfig(approach_share=bad)


def test_approach_share_outside_zero_to_one_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "--out", str(tmp_path / "s"), "--approach-share", "1.5"])
    assert exc.value.code == 2
    assert "--approach-share: must be a share in [0, 1], got '1.5'" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_the_share_decides_which_trials_fly_an_approach_and_not_which_one():
    full = make_plan(StudyConfig(n_pilots=6, n_trials=5, seed=2, approach_share=1.0))
    half = make_plan(StudyConfig(n_pilots=6, n_trials=5, seed=2, approach_share=0.5))
    none = make_plan(StudyConfig(n_pilots=6, n_trials=5, seed=2))
    assert all(t.approach is not None for t in full.trials)
    assert {t.approach.kind for t in full.trials} == set(APPROACH_KINDS)
    assert all(t.approach is None for t in none.trials)
    with_half = [t for t in half.trials if t.approach is not None]
    assert 5 <= len(with_half) <= 25  # a seeded draw per trial, about half of 30
    for h, f, n in zip(half.trials, full.trials, none.trials, strict=True):
        assert h.approach is None or h.approach == f.approach
        # the shape, task, order and flight seeds do not depend on the share
        assert h.task == f.task == n.task and h.order == f.order and h.seeds == f.seeds
    # the approach is the trial's: it does not depend on the cohort's size
    small = make_plan(StudyConfig(n_pilots=2, n_trials=3, seed=2, approach_share=1.0))
    by_key = {t.key: t.approach for t in full.trials}
    assert all(by_key[t.key] == t.approach for t in small.trials)


def test_the_share_reaches_the_plan_dict_and_back():
    plan = make_plan(StudyConfig(n_pilots=2, n_trials=2, seed=1, approach_share=1.0))
    d = plan.to_dict()
    assert d["config"]["approach_share"] == 1.0
    for spec, sd in zip(plan.trials, d["trials"], strict=True):
        assert sd["approach"] == {"kind": spec.approach.kind.value, "seed": spec.approach.seed}
        back = TrialSpec.from_dict(json.loads(json.dumps(sd)))
        assert back.approach == spec.approach and back.task == spec.task
    # without approaches the dicts hold no approach keys (plan.json as before)
    d0 = make_plan(StudyConfig(n_pilots=2, n_trials=2, seed=1)).to_dict()
    assert "approach_share" not in d0["config"]
    assert all("approach" not in t for t in d0["trials"])


def test_a_trial_approach_is_a_clear_path_to_the_orbit():
    plan = make_plan(StudyConfig(n_pilots=3, n_trials=3, seed=5, approach_share=1.0, **SMALL))
    for spec in plan.trials:
        ap = spec.approach.approach(spec.task, 0.3)
        assert ap.kind is spec.approach.kind
        assert np.allclose(ap.legs[-1].end, spec.task.intended_point(0.0))
        # the same draw every time: both conditions fly this very approach
        again = spec.approach.approach(spec.task, 0.3)
        assert np.array_equal(ap.sample_path(0.2), again.sample_path(0.2))
    with pytest.raises(ValueError, match="kind none"):
        TrialApproach(ApproachKind.NONE, 1)
    with pytest.raises(ValueError, match="seed"):
        TrialApproach(ApproachKind.HOVER, -1)


@pytest.fixture(scope="module")
def approach_trials(tiny_classifier):
    """Every trial of a small plan with an approach, flown both ways; the recogniser never
    commits (threshold 1), so the assistant never acts."""
    plan = make_plan(StudyConfig(n_pilots=1, n_trials=3, seed=4, threshold=1.0,
                                 round_offers=False, approach_share=1.0, **SMALL))
    return [run_trial(spec, plan.pilot(spec), plan.config, tiny_classifier)
            for spec in plan.trials]


def test_both_conditions_fly_the_same_approach(approach_trials):
    """Common random numbers with an approach: until the assistant acts, the two flights of a
    trial are the same flight, approach and all."""
    for res in approach_trials:
        man, ass = res.record("manual"), res.record("assisted")
        assert man.approach == ass.approach == res.spec.approach.kind.value
        for key in ("time_s", "distance_m", "smoothness_rad", "collisions", "orbit_time_s",
                    "orbit_distance_m", "orbit_smoothness_rad"):
            assert getattr(man, key) == getattr(ass, key), key
        assert np.array_equal(res.paths["manual"].position, res.paths["assisted"].position)


def test_the_orbit_part_is_measured_beside_the_whole_flight(approach_trials):
    for res in approach_trials:
        for r in res.records:
            assert r.completed
            assert 0.0 < r.orbit_time_s < r.time_s
            assert 0.0 < r.orbit_distance_m <= r.distance_m
            # the orbit part is about one revolution of the intended orbit
            assert 0.7 * r.intended_length_m < r.orbit_distance_m < 2.0 * r.intended_length_m
            assert r.orbit_smoothness_rad > 0.9 * 2 * math.pi
        # the whole flight begins where the approach does, not on the orbit
        start = res.paths["manual"].position[0]
        assert np.allclose(start, res.spec.approach.approach(res.spec.task, 0.3).start,
                           atol=1e-6)


def test_the_flights_share_every_sample_until_the_assistant_acts(tiny_classifier):
    """Both conditions of a trial with an approach fly the same samples up to the acceptance
    (the pilot's answer is the assistant's first effect on the flight)."""
    from autocomplete3d.sim.assisted import PilotBehaviour, fly_assisted
    from autocomplete3d.sim.runner import fly
    from autocomplete3d.sim.vehicle import TUM_SIMULATOR

    plan = make_plan(StudyConfig(n_pilots=1, n_trials=3, seed=4, approach_share=1.0, **SMALL))
    spec = plan.trials[0]
    ap = spec.approach.approach(spec.task, TUM_SIMULATOR.radius_m)
    seed = spec.seeds["manual"]
    f = fly(spec.task, plan.pilot(spec), seed=seed, approach=ap)
    a = fly_assisted(spec.task, plan.pilot(spec), seed=seed, approach=ap, hover_after_s=0.0,
                     behaviour=PilotBehaviour(answer="accept"))
    assert f.orbit_start_index == a.orbit_start_index > 0
    acc = a.first_event("accepted")
    end = len(f) if acc is None else int(np.searchsorted(a.t, acc.t)) + 1
    assert end > f.orbit_start_index
    assert np.array_equal(f.t[:end], a.t[:end])
    assert np.array_equal(f.position[:end], a.position[:end])
    if acc is not None:  # after it, the autopilot flies: the flights part
        assert not np.array_equal(f.position[end:end + 50], a.position[end:end + 50])


def _record(**kw) -> FlightRecord:
    base = dict(pilot_id="S01", skill="novice", trial=1, shape="cylinder", condition="manual",
                position=1, time_s=50.0, distance_m=40.0, smoothness_rad=12.0,
                min_clearance_m=1.0, collisions=0, completed=True, intended_length_m=30.0,
                intended_turning_rad=6.3)
    return FlightRecord(**{**base, **kw})


def _pairs(approach: bool) -> list[FlightRecord]:
    out = []
    for k in range(6):
        shape = ("cylinder", "cone", "box")[k % 3]
        ap = dict(approach="straight", orbit_time_s=40.0 + k, orbit_distance_m=30.0 + k,
                  orbit_smoothness_rad=9.0) if approach else {}
        out.append(_record(trial=k + 1, shape=shape, time_s=50.0 + k, distance_m=40.0 + k,
                           **ap))
        ap_a = dict(approach="straight", orbit_time_s=28.0 + 0.5 * k,
                    orbit_distance_m=24.0 + k, orbit_smoothness_rad=7.0) if approach else {}
        out.append(_record(trial=k + 1, shape=shape, condition="assisted", position=2,
                           time_s=38.0 + 1.5 * k, distance_m=34.0 + k, smoothness_rad=10.0,
                           suggested=shape, suggestion_right=True, accepted=True, **ap_a))
    return out


def test_without_approaches_trials_csv_has_its_former_columns(tmp_path):
    path = write_trials_csv(tmp_path / "trials.csv", _pairs(False))
    assert path.read_text().splitlines()[0] == BASE_COLUMNS
    s = analyse(_pairs(False), meta={"config": {}})
    assert "approach" not in s
    assert "Approach share" not in render_markdown(s)


def test_the_report_has_the_share_and_the_orbit_part(tmp_path):
    recs = _pairs(True)
    path = write_trials_csv(tmp_path / "trials.csv", recs)
    header = path.read_text().splitlines()[0]
    assert header == BASE_COLUMNS + "," + ",".join(APPROACH_COLUMNS)
    assert read_trials_csv(path) == recs
    s = analyse(recs, meta={"config": {"approach_share": 1.0},
                            "command": "autocomplete3d study --approach-share 1"})
    ap = s["approach"]
    assert ap["with_approach"] == ap["trials"] == 6 and ap["kinds"] == {"straight": 6}
    o = ap["orbit_metrics"]["time_s"]
    assert o["manual_mean"] == pytest.approx(42.5)
    assert o["assisted_mean"] == pytest.approx(28.0 + 0.5 * 2.5)
    assert ap["approach_part"]["time_s"] == pytest.approx(10.0)
    # the orbit part's reduction is the larger: the approach is the same in both conditions
    assert o["reduction"] > s["metrics"]["time_s"]["reduction"]
    md = render_markdown(s)
    assert "**Approach share 1**: 6 of 6 trials" in md
    assert "--approach-share 1" in md
    assert "## Whole flight and orbit part" in md
    assert f"{100 * o['reduction']:+.1f} %" in md


def test_a_flight_without_an_approach_counts_whole_in_the_orbit_part():
    recs = _pairs(True)
    # trial 1 without an approach: its orbit part is its whole flight
    recs[:2] = [dataclasses.replace(r, approach=None, orbit_time_s=None, orbit_distance_m=None,
                                    orbit_smoothness_rad=None) for r in recs[:2]]
    ap = analyse(recs)["approach"]
    assert ap["with_approach"] == 5
    man = [42.5 * 6 - 40.0 + 50.0]
    assert ap["orbit_metrics"]["time_s"]["manual_mean"] == pytest.approx(man[0] / 6)


@pytest.mark.slow
def test_a_tiny_study_with_approaches_says_so(tmp_path, tiny_model_dir):
    out = tmp_path / "study"
    assert main(["study", "--pilots", "1", "--trials", "2", "--seed", "3", "--out", str(out),
                 "--model", str(tiny_model_dir), "--no-progress", "--approach-share", "1"]) == 0
    md = (out / "report.md").read_text()
    assert "--approach-share 1\n" in md and "**Approach share 1**: 2 of 2 trials" in md
    s = json.loads((out / "summary.json").read_text())
    assert s["meta"]["config"]["approach_share"] == 1.0
    assert all("approach" in t for t in json.loads((out / "plan.json").read_text())["trials"])
    assert all(r.approach is not None and r.orbit_time_s is not None
               for r in read_trials_csv(out / "trials.csv"))


def test_the_report_breaks_the_reductions_down_by_approach():
    recs = _pairs(True)
    recs[:4] = [dataclasses.replace(r, approach="takeoff") for r in recs[:4]]
    s = analyse(recs)
    kinds = s["approach"]["per_kind"]
    assert set(kinds) == {"takeoff", "straight"}
    assert kinds["takeoff"]["pairs"] == kinds["takeoff"]["accepted"] == 2
    assert kinds["straight"]["orbit"]["time_s"]["n"] == 4
    md = render_markdown(s)
    assert "| after takeoff (accepted 2) | 2 |" in md
    assert "| after straight (accepted 4) | 4 |" in md
