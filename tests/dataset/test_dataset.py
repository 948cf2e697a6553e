"""Dataset: generation, round trip, schema errors, torn rows, splits and class balance."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from autocomplete3d.dataset.generate import (
    GenerationConfig,
    class_counts,
    generate_dataset,
    make_cohort,
)
from autocomplete3d.dataset.io import (
    SCHEMA_VERSION,
    DatasetError,
    Motion,
    MotionWriter,
    load_dataset,
    split_by_pilot,
)
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import PRESETS
from autocomplete3d.types import Shape

# Short orbits keep generation fast; the recipe is the generator's own otherwise.
FAST = GenerationConfig(revolutions=(0.15, 0.2), sim_rate_hz=50.0)


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ds") / "small"
    generate_dataset(4, seed=3, out=out, pilots=3, config=FAST, progress=False)
    return out


def test_generated_dataset_round_trips_exactly_to_fly(small):
    ds = load_dataset(small)
    assert ds.manifest["schema_version"] == SCHEMA_VERSION
    assert ds.manifest["complete"] is True
    assert len(ds) == 4 and ds.warnings == ()
    assert ds.class_counts == {"cylinder": 2, "cone": 1, "box": 1}
    assert ds.manifest["class_counts"] == ds.class_counts
    for m in ds:
        assert m.source == "sim" and m.orbit_angle is not None
        tr = m.truth
        task = m.task()
        assert task.shape is m.shape
        pilot = ds.manifest["pilots"][m.pilot_id]
        assert pilot["skill"] == tr["skill"]
        again = fly(task, _pilot(tr), seed=tr["seed"],
                    vehicle_params=PRESETS[tr["vehicle"]], sim_rate_hz=tr["sim_rate_hz"],
                    max_time_s=tr["max_time_s"])
        np.testing.assert_array_equal(m.t, again.t)
        np.testing.assert_array_equal(m.velocity, again.command_world)
        np.testing.assert_array_equal(m.position, again.position)
        np.testing.assert_array_equal(m.orbit_angle, again.orbit_angle)
        assert m.sample_rate_hz == again.sample_rate_hz
        assert again.completed and not tr["collided"]
        assert 10.0 <= m.sample_rate_hz <= 50.0


def _pilot(truth):
    from autocomplete3d.sim.pilots import PilotParams

    return PilotParams.from_dict(truth["pilot"])


def test_same_seed_same_dataset_for_any_workers(small, tmp_path):
    out = tmp_path / "again"
    generate_dataset(4, seed=3, out=out, pilots=3, config=FAST, workers=2, progress=False)
    assert (out / "motions.jsonl").read_text() == (small / "motions.jsonl").read_text()
    for f in sorted((small / "motions").iterdir()):
        assert (out / "motions" / f.name).read_bytes() == f.read_bytes()
    other = tmp_path / "other"
    generate_dataset(1, seed=4, out=other, pilots=3, config=FAST, progress=False)
    assert (other / "motions/m000000.csv").read_bytes() != (
        small / "motions/m000000.csv").read_bytes()


def test_generate_refuses_a_non_empty_out_and_bad_arguments(small, tmp_path):
    with pytest.raises(ValueError, match="already exists"):
        generate_dataset(3, seed=0, out=small, progress=False)
    with pytest.raises(ValueError, match="balance"):
        generate_dataset(3, seed=0, out=tmp_path / "a", balance="skewed", progress=False)
    with pytest.raises(ValueError, match="n must be"):
        generate_dataset(0, seed=0, out=tmp_path / "b", progress=False)
    with pytest.raises(ValueError, match="workers"):
        generate_dataset(3, seed=0, out=tmp_path / "c", workers=0, progress=False)


def test_class_balance_balanced_and_thesis():
    assert class_counts(791, "thesis") == {Shape.CYLINDER: 295, Shape.CONE: 217, Shape.BOX: 279}
    c = class_counts(100, "thesis")
    assert sum(c.values()) == 100
    assert c == {Shape.CYLINDER: 37, Shape.CONE: 28, Shape.BOX: 35}
    assert class_counts(10) == {Shape.CYLINDER: 4, Shape.CONE: 3, Shape.BOX: 3}
    assert set(class_counts(9).values()) == {3}


def test_cohort_cycles_skills_and_is_seeded():
    a = make_cohort(8, seed=1)
    assert [p.skill.value for p in a[:4]] == ["novice", "intermediate", "skilled", "expert"]
    assert a == make_cohort(8, seed=1) and a != make_cohort(8, seed=2)


# ------------------------------------------------------------------ writer / loader
def _write(root, mid, shape="cone", pilot="ui-p1", n=5, source="ui", oa=True):
    with MotionWriter(root, mid, shape, source=source, pilot_id=pilot, sample_rate_hz=20.0,
                      truth={"note": "test"}) as w:
        for k in range(n):
            w.write_sample(0.05 * k, [0.1 * k, 0.0, -0.2], [1.0, 2.0 + k, 3.0],
                           0.01 * k if oa else None)


def test_ui_recording_round_trip_and_unknown_orbit_angle(tmp_path):
    root = tmp_path / "rec"
    _write(root, "a1", oa=False)
    _write(root, "a2", shape="box", pilot="ui-p2")
    ds = load_dataset(root)
    assert ds.manifest["source"] == "ui"
    a1, a2 = ds.by_id("a1"), ds.by_id("a2")
    assert a1.orbit_angle is None and a1.shape is Shape.CONE
    np.testing.assert_array_equal(a2.orbit_angle, 0.01 * np.arange(5))
    np.testing.assert_array_equal(a2.position[:, 1], 2.0 + np.arange(5))
    assert a2.truth == {"note": "test"} and a2.sample_rate_hz == 20.0
    with pytest.raises(ValueError, match="already exists"):
        _write(root, "a1")
    with pytest.raises(ValueError, match="motion_id"):
        MotionWriter(root, "../escape", "cone")
    w = MotionWriter(root, "a3", "cone")
    w.write_sample(1.0, [0, 0, 0], [0, 0, 1])
    with pytest.raises(ValueError, match="increasing"):
        w.write_sample(1.0, [0, 0, 0], [0, 0, 1])
    w.close()


def test_rows_are_flushed_as_written_and_a_torn_last_row_is_dropped(tmp_path):
    root = tmp_path / "crash"
    w = MotionWriter(root, "live", "cylinder", pilot_id="ui-p1")
    for k in range(4):
        w.write_sample(0.1 * k, [1, 0, 0], [0, 0, 1])
    csv = root / "motions/live.csv"
    assert csv.read_text().count("\n") == 5  # already on disk before close
    # An unfinished recording: listed as a warning, not an error.
    assert any("not listed" in s for s in load_dataset(root).warnings)
    w.close()
    with open(csv, "a") as f:
        f.write("0.4,1.0,0.0,0.0,0.0,0")  # the crash tore the next row
    ds = load_dataset(root)
    assert len(ds[0]) == 4 and ds[0].truncated
    assert len(ds.warnings) == 1 and "torn" in ds.warnings[0]


def test_bad_dataset_directories_give_clear_errors(tmp_path):
    with pytest.raises(DatasetError, match="no such dataset directory"):
        load_dataset(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="no manifest"):
        load_dataset(tmp_path / "empty")
    root = tmp_path / "d"
    _write(root, "a1")
    _write(root, "a2")
    manifest = root / "manifest.json"
    good = manifest.read_text()
    manifest.write_text("{not json")
    with pytest.raises(DatasetError, match="manifest.json: not valid JSON"):
        load_dataset(root)
    manifest.write_text(json.dumps({**json.loads(good), "schema_version": 99}))
    with pytest.raises(DatasetError, match="schema_version 99"):
        load_dataset(root)
    manifest.write_text(good)
    index = root / "motions.jsonl"
    lines = index.read_text().splitlines()
    index.write_text(lines[0] + "\n{garbled\n")
    with pytest.raises(DatasetError, match="motions.jsonl line 2: not valid JSON"):
        load_dataset(root)
    index.write_text(lines[0] + "\n" + lines[0] + "\n")
    with pytest.raises(DatasetError, match="line 2: duplicate motion id"):
        load_dataset(root)
    rec = json.loads(lines[1])
    index.write_text(lines[0] + "\n" + json.dumps({**rec, "shape": "sphere"}) + "\n")
    with pytest.raises(DatasetError, match="line 2: unknown shape 'sphere'"):
        load_dataset(root)
    index.write_text(lines[0] + "\n" + json.dumps({**rec, "file": "motions/gone.csv"}) + "\n")
    with pytest.raises(DatasetError, match="gone.csv .*no such file"):
        load_dataset(root)
    index.write_text("\n".join(lines) + "\n")
    csv = root / "motions/a2.csv"
    rows = csv.read_text().split("\n")
    csv.write_text("\n".join(rows[:2] + ["0.5,1,2,x,4,5,6,"] + rows[2:]))
    with pytest.raises(DatasetError, match=r"a2.csv line 3: not a number"):
        load_dataset(root)
    csv.write_text("t,vx,vy\n" + "\n".join(rows[1:]))
    with pytest.raises(DatasetError, match="a2.csv line 1: header"):
        load_dataset(root)


# ------------------------------------------------------------------ splits
def _motions(n_pilots=12, per=5):
    rng = np.random.default_rng(0)
    out = []
    shapes = [Shape.CYLINDER, Shape.CONE, Shape.BOX]
    for p in range(n_pilots):
        for k in range(per):
            out.append(Motion(f"m{p}-{k}", shapes[int(rng.integers(3))], np.arange(3.0),
                              np.zeros((3, 3)), np.zeros((3, 3)), None, f"p{p}", "sim", 20.0))
    return out


def test_split_by_pilot_is_disjoint_complete_and_near_the_fractions():
    motions = _motions(20, 6)
    train, val, test = split_by_pilot(motions, (0.7, 0.15, 0.15), seed=1)
    pilots = [{m.pilot_id for m in s} for s in (train, val, test)]
    assert not (pilots[0] & pilots[1] or pilots[0] & pilots[2] or pilots[1] & pilots[2])
    assert sorted(m.id for s in (train, val, test) for m in s) == sorted(m.id for m in motions)
    n = len(motions)
    assert abs(len(train) / n - 0.7) < 0.08 and len(val) > 0 and len(test) > 0
    for s in (train, val, test):  # every class in every split
        assert {m.shape for m in s} == set(Shape)
    assert split_by_pilot(motions, seed=1) == (train, val, test)
    assert split_by_pilot(motions, seed=2) != (train, val, test)


def test_split_by_pilot_of_a_generated_dataset(small):
    ds = load_dataset(small)
    parts = split_by_pilot(ds, (0.5, 0.5, 0.0))
    assert parts[2] == ()
    parts = parts[:2]
    assert all(len(p) > 0 for p in parts)
    ids = [{m.pilot_id for m in p} for p in parts]
    assert sum(len(i) for i in ids) == len(set().union(*ids)) == len(ds.pilot_ids)


def test_split_by_pilot_rejects_bad_fractions_and_too_few_pilots():
    with pytest.raises(ValueError, match="fractions"):
        split_by_pilot(_motions(), (0.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="at least 3 pilots"):
        split_by_pilot(_motions(2), (0.6, 0.2, 0.2))
    train, val, test = split_by_pilot(_motions(2), (0.5, 0.5, 0.0))
    assert test == () and len(train) and len(val)


def test_cli_generates_a_loadable_dataset(tmp_path, capsys):
    from autocomplete3d.cli import main

    out = tmp_path / "cli"
    assert main(["dataset", "generate", "--n", "1", "--seed", "2", "--out", str(out),
                 "--balance", "thesis"]) == 0
    ds = load_dataset(out)
    assert len(ds) == 1 and ds.manifest["balance"] == "thesis"
    assert ds[0].shape is Shape.CYLINDER  # the largest thesis class takes a single motion
    assert ds.manifest["created_by_command"].startswith("autocomplete3d dataset generate --n 1")
    assert main(["dataset", "generate", "--n", "1", "--out", str(out)]) == 2  # not empty
    assert "already exists" in capsys.readouterr().err
    twice = tmp_path / "twice"
    assert main(["dataset", "generate", "--n", "1", "--out", str(twice),
                 "--revolutions", "2", "2.5"]) == 0
    ds = load_dataset(twice)
    assert ds.manifest["config"]["revolutions"] == [2.0, 2.5]
    assert 2.0 <= ds[0].truth["revolutions"] <= 2.5
    assert ds.manifest["created_by_command"].endswith("--balance balanced --revolutions 2 2.5")
    assert main(["dataset", "generate", "--n", "1", "--out", str(tmp_path / "bad"),
                 "--revolutions", "3", "2"]) == 2
    assert "revolutions" in capsys.readouterr().err
