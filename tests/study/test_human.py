"""Human-study files: plan, incremental flight files, collisions, TLX, and the analysis of
hand-made paths with known time, distance and total turning."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from autocomplete3d.study.human import (
    HumanTrialRecorder,
    analyze,
    init_study,
    load_human_study,
    next_step,
    participant_plan,
    save_tlx,
)
from autocomplete3d.study.plan import StudyConfig, participant_trials
from autocomplete3d.study.tlx import PAIRS

WRONG = {"cylinder": "cone", "cone": "box", "box": "cylinder"}
RATINGS = {"mental_demand": 70, "physical_demand": 40, "temporal_demand": 50,
           "performance": 30, "effort": 60, "frustration": 20}


def square_path(side: float, corners: int, z: float = 3.0, step: float = 0.05) -> np.ndarray:
    """Along the sides of a square from (0, 0, z), anticlockwise, turning ``corners`` times:
    length ``side * (corners + 1)``, total turning ``corners * pi / 2``."""
    pts = [np.zeros(2)]
    heading = np.array([1.0, 0.0])
    for _ in range(corners + 1):
        n = int(round(side / step))
        for _ in range(n):
            pts.append(pts[-1] + heading * step)
        heading = np.array([-heading[1], heading[0]])
    xy = np.array(pts)
    return np.column_stack([xy, np.full(len(xy), z)]) + np.array([10.0, 10.0, 0.0])


def _fly(root, pid, spec, cond, path, dt=0.1, **kw):
    rec = HumanTrialRecorder(root, pid, spec, cond)
    for k, p in enumerate(path):
        rec.sample(100.0 + k * dt, p, autopilot=kw.get("auto_from", 10**9) <= k)
    if "suggest" in kw:
        rec.suggested(100.5, kw["suggest"])
        rec.accepted(101.0)
    return rec.finish(completed=True)


def test_plan_matches_the_simulated_study_and_is_kept(tmp_path):
    init_study(tmp_path, seed=7, n_trials=3)
    specs = participant_plan(tmp_path, "P01", 0)
    twin = participant_trials(StudyConfig(n_trials=3, seed=7), 0, pilot_id="P01")
    assert [s.to_dict() for s in specs] == [s.to_dict() for s in twin]
    assert [s.to_dict() for s in participant_plan(tmp_path, "P01", 0)] == \
        [s.to_dict() for s in specs]
    with pytest.raises(ValueError, match="index"):
        participant_plan(tmp_path, "P01", 1)
    with pytest.raises(ValueError, match="participant id"):
        participant_plan(tmp_path, "../evil", 2)
    with pytest.raises(ValueError, match="seed"):
        init_study(tmp_path, seed=8, n_trials=3)


def test_recorder_writes_as_it_goes_and_restarts_on_collision(tmp_path):
    init_study(tmp_path, seed=0, n_trials=2)
    spec = participant_plan(tmp_path, "P02", 1)[0]
    rec = HumanTrialRecorder(tmp_path, "P02", spec, "manual")
    rec.sample(0.0, [1.0, 2.0, 3.0])
    rec.sample(0.1, [1.1, 2.0, 3.0])
    f = tmp_path / "participants" / "P02" / "t1-manual.csv"
    assert len(f.read_text().splitlines()) == 3  # flushed before the flight ends
    with pytest.raises(ValueError, match="increase"):
        rec.sample(0.1, [1.2, 2.0, 3.0])
    rec.collision()
    assert (f.parent / "t1-manual.attempt1.csv").exists()
    assert len(f.read_text().splitlines()) == 1
    rec.sample(0.0, [0.0, 0.0, 1.0])
    rec.sample(0.5, [0.0, 1.0, 1.0])
    out = json.loads(rec.finish().read_text())
    assert out["collisions"] == 1 and out["completed"] and out["samples"] == 2
    with pytest.raises(ValueError, match="already recorded"):
        HumanTrialRecorder(tmp_path, "P02", spec, "manual")


def test_next_step_walks_the_plan_in_order(tmp_path):
    init_study(tmp_path, seed=1, n_trials=2)
    specs = participant_plan(tmp_path, "P03", 0)
    path = square_path(2.0, 1)
    seen = []
    while (step := next_step(tmp_path, "P03")) is not None:
        seen.append((step.action, step.spec.trial, step.condition))
        if step.action == "fly":
            _fly(tmp_path, "P03", step.spec, step.condition, path)
        else:
            save_tlx(tmp_path, "P03", step.spec.trial, step.condition, RATINGS)
    expected = []
    for s in specs:
        for c in s.order:
            expected += [("fly", s.trial, c), ("tlx", s.trial, c)]
    assert seen == expected


def test_save_tlx_validates(tmp_path):
    with pytest.raises(ValueError, match="effort"):
        save_tlx(tmp_path, "P04", 1, "manual", {**RATINGS, "effort": 120})
    d = save_tlx(tmp_path, "P04", 1, "manual", RATINGS, [p[0] for p in PAIRS])
    assert d["weighted"] is not None and d["raw"] == pytest.approx(45.0)


def _hand_made_study(tmp_path):
    init_study(tmp_path, seed=2, n_trials=2)
    for i, pid in enumerate(["P10", "P11"]):
        for spec in participant_plan(tmp_path, pid, i):
            # manual: a 4 m square path with 3 corners; assisted: 2 corners, last part by
            # the "autopilot". 0.05 m steps every 0.1 s.
            man, ass = square_path(4.0, 3), square_path(4.0, 2)
            _fly(tmp_path, pid, spec, "manual", man)
            _fly(tmp_path, pid, spec, "assisted", ass, auto_from=200,
                 suggest=spec.shape.value if i == 0 else WRONG[spec.shape.value])
            for cond in ("manual", "assisted"):
                save_tlx(tmp_path, pid, spec.trial, cond,
                         {**RATINGS, "effort": 60 if cond == "manual" else 30})


def test_analysis_of_hand_made_paths_has_the_known_metrics(tmp_path):
    _hand_made_study(tmp_path)
    records, tasks, paths, tlx = load_human_study(tmp_path)
    assert len(records) == 8 and len(tlx) == 8
    for r in records:
        if r.condition == "manual":
            assert r.distance_m == pytest.approx(16.0, abs=1e-9)
            assert r.smoothness_rad == pytest.approx(3 * math.pi / 2, abs=1e-9)
            assert r.time_s == pytest.approx(0.1 * (16.0 / 0.05))
        else:
            assert r.distance_m == pytest.approx(12.0, abs=1e-9)
            assert r.smoothness_rad == pytest.approx(math.pi, abs=1e-9)
            assert r.accepted and r.accept_time_s == pytest.approx(1.0)
        assert r.skill == "human"
    assert paths["P10-t1"]["assisted"].autopilot.sum() == len(square_path(4.0, 2)) - 200


@pytest.mark.slow
def test_analyze_builds_the_report_with_tlx(tmp_path):
    _hand_made_study(tmp_path)
    summary = analyze(tmp_path, command="autocomplete3d study analyze X")
    assert summary["kind"] == "human" and summary["pairs"] == 4
    assert summary["metrics"]["distance_m"]["reduction"] == pytest.approx(0.25)
    assert summary["metrics"]["smoothness_rad"]["reduction"] == pytest.approx(1 / 3)
    assert summary["suggestion_accuracy"] == pytest.approx(0.5)
    assert summary["tlx"]["subscales"]["effort"]["reduction"] == pytest.approx(0.5)
    assert summary["tlx"]["raw"]["assisted_mean"] == pytest.approx(40.0)
    report = (tmp_path / "report" / "report.md").read_text()
    assert "human participants" in report and "NASA-TLX" in report
    assert (tmp_path / "report" / "bars.png").stat().st_size > 10_000
    assert (tmp_path / "report" / "trajectories.png").exists()
    with (tmp_path / "report" / "trials.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 8


def test_open_study_reuses_an_existing_study_and_refuses_a_different_one(tmp_path):
    from autocomplete3d.study.human import open_study

    assert open_study(tmp_path / "new")["n_trials"] == 5  # defaults for a new study
    init_study(tmp_path / "s", seed=4, n_trials=2)
    assert (open_study(tmp_path / "s")["seed"], open_study(tmp_path / "s")["n_trials"]) == (4, 2)
    assert open_study(tmp_path / "s", seed=4)["n_trials"] == 2
    with pytest.raises(ValueError, match="not 4 and 3"):
        open_study(tmp_path / "s", n_trials=3)


def test_join_participant_numbers_participants_in_order_and_counts_steps(tmp_path):
    from autocomplete3d.study.human import check_participant_id, join_participant, steps_done

    init_study(tmp_path, seed=2, n_trials=2)
    a = join_participant(tmp_path, "A")
    b = join_participant(tmp_path, "B")
    assert (a[0].pilot_index, b[0].pilot_index) == (0, 1)
    assert [s.to_dict() for s in join_participant(tmp_path, "A")] == [s.to_dict() for s in a]
    assert steps_done(tmp_path, "A") == (0, 8)
    cond = a[0].order[0]
    _fly(tmp_path, "A", a[0], cond, square_path(2.0, 1))
    assert steps_done(tmp_path, "A") == (1, 8)
    save_tlx(tmp_path, "A", 1, cond, RATINGS)
    assert steps_done(tmp_path, "A") == (2, 8)
    assert check_participant_id("P-01.x") == "P-01.x"
    for bad in ("", "-a", "a b", "../a", "x" * 65, 7):
        with pytest.raises(ValueError, match="participant id must be"):
            check_participant_id(bad)


def test_an_interrupted_flight_is_kept_and_its_collisions_count(tmp_path):
    init_study(tmp_path, seed=1, n_trials=1)
    spec = participant_plan(tmp_path, "P", 0)[0]
    cond = spec.order[0]
    rec = HumanTrialRecorder(tmp_path, "P", spec, cond)
    rec.sample(0.0, [1, 2, 3])
    rec.collision()
    rec.sample(1.0, [1, 2, 3])
    rec.sample(2.0, [1, 2, 4])
    rec.abort()  # the participant left (or the program stopped) mid-flight
    assert next_step(tmp_path, "P").action == "fly"
    pdir = tmp_path / "participants" / "P"
    rec = HumanTrialRecorder(tmp_path, "P", spec, cond)
    assert rec.collisions == 1
    kept = (pdir / f"t1-{cond}.interrupted1.csv").read_text().splitlines()
    assert kept == ["t,x,y,z,autopilot", "1.0000,1.0000,2.0000,3.0000,0",
                    "2.0000,1.0000,2.0000,4.0000,0"]
    rec.sample(5.0, [0, 0, 1])
    rec.collision()  # numbering goes on after the kept attempt
    assert (pdir / f"t1-{cond}.attempt2.csv").exists()
    assert (pdir / f"t1-{cond}.attempt1.csv").read_text().count("\n") == 2
    for k, p in enumerate(square_path(2.0, 1)):
        rec.sample(10.0 + 0.1 * k, p)
    out = json.loads(rec.finish().read_text())
    assert out["collisions"] == 2 and out["completed"]
