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
    compact_dataset,
    export_dataset,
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
    assert (out / "samples.parquet").read_bytes() == (small / "samples.parquet").read_bytes()
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "motions.jsonl",
                                                     "samples.parquet"]  # parts compacted
    other = tmp_path / "other"
    generate_dataset(1, seed=4, out=other, pilots=3, config=FAST, progress=False)
    assert load_dataset(other)[0].t.tolist() != load_dataset(small)[0].t.tolist()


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


def test_streamed_rows_are_journaled_until_close_then_one_parquet_file(tmp_path):
    root = tmp_path / "rec"
    w = MotionWriter(root, "live", "cylinder", pilot_id="ui-p1")
    for k in range(4):
        w.write_sample(0.1 * k, [1, 0, 0], [0, 0, 1])
    journal = root / "motions/live.csv"
    assert journal.read_text().count("\n") == 5  # already on disk before close
    # An unfinished recording: listed as a warning, not an error.
    assert any("motions/live.csv: not listed" in s for s in load_dataset(root).warnings)
    w.close()
    assert not journal.exists() and (root / "parts/live.parquet").is_file()
    _write(root, "next", shape="box")
    assert compact_dataset(root) == root / "samples.parquet"
    assert sorted(p.name for p in root.iterdir()) == ["manifest.json", "motions.jsonl",
                                                      "samples.parquet"]
    ds = load_dataset(root)
    assert [m.id for m in ds] == ["live", "next"] and ds.warnings == ()
    assert ds.manifest["schema_version"] == SCHEMA_VERSION == 2
    np.testing.assert_array_equal(ds[0].t, 0.1 * np.arange(4))
    with pytest.raises(ValueError, match="already exists"):  # also once compacted
        MotionWriter(root, "live", "cone")
    _write(root, "third")  # a compacted dataset takes more motions
    compact_dataset(root)
    assert [m.id for m in load_dataset(root)] == ["live", "next", "third"]


_CRASH = """
import os, sys
from autocomplete3d.dataset.io import MotionWriter
root = sys.argv[1]
for name in ("a", "b"):
    with MotionWriter(root, name, "cone", pilot_id="p") as w:
        w.write_flight([0.0, 0.1], [[1, 0, 0]] * 2, [[0, 0, 1]] * 2, [0.0, 0.2])
w = MotionWriter(root, "c", "box", pilot_id="p")
for k in range(7):
    w.write_sample(0.1 * k, [0.1 * k, 0, 0], [0, 0, 1])
os._exit(1)  # dies mid-recording: nothing closed, no buffer flushed at exit
"""


def test_a_process_killed_mid_recording_keeps_closed_motions_and_every_row(tmp_path):
    import subprocess
    import sys

    root = tmp_path / "crash"
    r = subprocess.run([sys.executable, "-c", _CRASH, str(root)], timeout=120)
    assert r.returncode == 1
    ds = load_dataset(root)
    assert [m.id for m in ds] == ["a", "b"]
    np.testing.assert_array_equal(ds.by_id("b").orbit_angle, [0.0, 0.2])
    assert ds.warnings == ("motions/c.csv: not listed in motions.jsonl (an unfinished "
                           "recording?)",)
    rows = (root / "motions/c.csv").read_text().splitlines()
    assert len(rows) == 1 + 7 and rows[-1] == "0.6000000000000001,0.6000000000000001,0.0,0.0," \
        "0.0,0.0,1.0,"


def test_compaction_interrupted_at_any_step_leaves_the_same_motions(tmp_path):
    import shutil

    root = tmp_path / "d"
    for k, shape in enumerate(["cone", "box", "cylinder"]):
        _write(root, f"a{k}", shape=shape, n=3 + k)
    compact_dataset(root)
    _write(root, "b0")
    _write(root, "b1", oa=False)
    want = [(m.id, m.t.tolist(), m.position.tolist()) for m in load_dataset(root)]
    index = (root / "motions.jsonl").read_text()
    parts = {p.name: p.read_bytes() for p in (root / "parts").iterdir()}
    done = tmp_path / "done"
    shutil.copytree(root, done)
    compact_dataset(done)
    # Died after the new samples.parquet was renamed in, before the index was rewritten:
    (root / "samples.parquet").write_bytes((done / "samples.parquet").read_bytes())
    got = load_dataset(root)
    assert [(m.id, m.t.tolist(), m.position.tolist()) for m in got] == want
    assert got.warnings == ()
    # Died after the index was rewritten, before the parts were deleted:
    (root / "motions.jsonl").write_text((done / "motions.jsonl").read_text())
    got = load_dataset(root)
    assert [(m.id, m.t.tolist(), m.position.tolist()) for m in got] == want
    assert got.warnings == ()
    # Compacting again from the first state gives no duplicate rows.
    (root / "motions.jsonl").write_text(index)
    for name, data in parts.items():
        (root / "parts" / name).write_bytes(data)
    compact_dataset(root)
    assert (root / "samples.parquet").read_bytes() == (done / "samples.parquet").read_bytes()
    assert [(m.id, m.t.tolist(), m.position.tolist()) for m in load_dataset(root)] == want


def test_samples_parquet_is_plain_float64_columns_one_row_per_sample(small):
    import pyarrow.parquet as pq

    table = pq.read_table(small / "samples.parquet")
    assert table.column_names == ["motion_id", "t", "vx", "vy", "vz", "x", "y", "z",
                                  "orbit_angle"]
    assert {str(table.schema.field(c).type) for c in table.column_names[1:]} == {"double"}
    assert table.schema.field("vx").metadata == {b"unit": b"m/s"}
    ds = load_dataset(small)
    assert table.num_rows == sum(len(m) for m in ds)
    first = ds[0]
    rows = table.slice(0, len(first))
    assert set(rows.column("motion_id").to_pylist()) == {first.id}
    np.testing.assert_array_equal(rows.column("t").to_numpy(), first.t)
    np.testing.assert_array_equal(rows.column("vy").to_numpy(), first.velocity[:, 1])


# A version-1 dataset as the one-CSV-per-motion writer laid it out (orbit_angle empty in the
# UI motion; a crash tore the last row of c2).
_V1_MANIFEST = {"format": "autocomplete3d.dataset", "generator": "autocomplete3d 0.1.0",
                "schema_version": 1, "source": "ui"}
_V1_INDEX = [
    {"file": "motions/c1.csv", "id": "c1", "n_samples": 3, "pilot_id": "p1",
     "sample_rate_hz": 20.0, "shape": "cone", "source": "sim", "truth": {"seed": 1}},
    {"file": "motions/c2.csv", "id": "c2", "n_samples": 2, "pilot_id": "p2",
     "sample_rate_hz": None, "shape": "box", "source": "ui", "truth": {}},
]
_V1_CSV = {
    "c1": "t,vx,vy,vz,x,y,z,orbit_angle\n"
          "0.0,0.1,-0.30000000000000004,0.0,1.0,2.0,3.0,0.0\n"
          "0.05,0.2,1e-05,-0.0,1.1,2.0,3.0,0.012345678901234568\n"
          "0.1,0.30000000000000004,2.5,0.0,1.2000000000000002,2.0,3.0,0.025\n",
    "c2": "t,vx,vy,vz,x,y,z,orbit_angle\n"
          "0.0,1.0,0.0,0.0,5.0,5.0,1.5,\n"
          "0.016666666666666666,1.0,0.0,0.0,5.016666666666667,5.0,1.5,\n"
          "0.03333,1.0,0.0",
}


def _v1(root: Path) -> Path:
    (root / "motions").mkdir(parents=True)
    (root / "manifest.json").write_text(json.dumps(_V1_MANIFEST))
    (root / "motions.jsonl").write_text("".join(json.dumps(r) + "\n" for r in _V1_INDEX))
    for mid, text in _V1_CSV.items():
        (root / "motions" / f"{mid}.csv").write_text(text)
    return root


def test_a_version_1_dataset_loads_as_it_was_written(tmp_path):
    ds = load_dataset(_v1(tmp_path / "v1"))
    assert ds.manifest["schema_version"] == 1
    c1, c2 = ds
    assert c1.t.tolist() == [0.0, 0.05, 0.1]
    assert c1.velocity[:, 1].tolist() == [-0.30000000000000004, 1e-05, 2.5]
    assert c1.orbit_angle.tolist() == [0.0, 0.012345678901234568, 0.025]
    assert c1.position[2].tolist() == [1.2000000000000002, 2.0, 3.0]
    assert c1.truth == {"seed": 1} and c1.sample_rate_hz == 20.0
    assert c2.orbit_angle is None and len(c2) == 2 and c2.truncated
    assert np.isnan(c2.sample_rate_hz) and c2.shape is Shape.BOX
    assert ds.warnings == ("motions/c2.csv: dropped a torn last row",)


def test_export_to_csv_and_to_parquet_keeps_every_array(tmp_path, small):
    for src in (small, _v1(tmp_path / "v1")):
        ds = load_dataset(src)
        for layout in ("csv", "parquet"):
            out = export_dataset(src, tmp_path / f"{src.name}-{layout}", layout)
            back = load_dataset(out)
            assert back.manifest["schema_version"] == (1 if layout == "csv" else 2)
            assert {k: v for k, v in back.manifest.items() if k != "schema_version"} == {
                k: v for k, v in ds.manifest.items() if k != "schema_version"}
            assert [m.id for m in back] == [m.id for m in ds] and back.warnings == ()
            for a, b in zip(ds, back, strict=True):
                for name in ("t", "velocity", "position"):
                    np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
                assert (a.orbit_angle is None) == (b.orbit_angle is None)
                if a.orbit_angle is not None:
                    np.testing.assert_array_equal(a.orbit_angle, b.orbit_angle)
                assert (a.shape, a.pilot_id, a.source, a.truth) == (
                    b.shape, b.pilot_id, b.source, b.truth)
                assert a.sample_rate_hz == b.sample_rate_hz or np.isnan(b.sample_rate_hz)
    csv_out = tmp_path / "small-csv"
    assert sorted(p.name for p in (csv_out / "motions").iterdir()) == [
        f"{m.id}.csv" for m in load_dataset(small)]
    with pytest.raises(ValueError, match="already exists"):
        export_dataset(small, csv_out, "csv")
    with pytest.raises(ValueError, match="layout"):
        export_dataset(small, tmp_path / "x", "feather")


def test_recording_into_a_version_1_dataset_upgrades_it_and_keeps_its_csvs(tmp_path):
    root = _v1(tmp_path / "v1")
    with pytest.raises(ValueError, match="already exists"):
        MotionWriter(root, "c1", "cone")
    _write(root, "new", shape="cylinder")
    compact_dataset(root)
    ds = load_dataset(root)
    assert ds.manifest["schema_version"] == 2
    assert [m.id for m in ds] == ["c1", "c2", "new"]
    assert (root / "motions/c1.csv").read_text() == _V1_CSV["c1"]
    assert ds.by_id("new").position[:, 1].tolist() == [2.0, 3.0, 4.0, 5.0, 6.0]


def test_cli_exports_a_dataset_as_csv(tmp_path, small, capsys):
    from autocomplete3d.cli import main

    out = tmp_path / "as-csv"
    assert main(["dataset", "export", str(small), "--csv", str(out)]) == 0
    assert "4 motions" in capsys.readouterr().out
    assert (out / "motions/m000000.csv").read_text().startswith("t,vx,vy,vz,x,y,z,orbit_angle\n")
    back = tmp_path / "back"
    assert main(["dataset", "export", str(out), "--parquet", str(back)]) == 0
    assert (back / "samples.parquet").read_bytes() == (small / "samples.parquet").read_bytes()
    assert main(["dataset", "export", str(tmp_path / "nothing"), "--csv", str(tmp_path / "n")]
                ) == 2
    assert "no such dataset directory" in capsys.readouterr().err


def test_bad_dataset_directories_give_clear_errors(tmp_path):
    with pytest.raises(DatasetError, match="no such dataset directory"):
        load_dataset(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="no manifest"):
        load_dataset(tmp_path / "empty")
    root = tmp_path / "d"
    _write(root, "a1")
    _write(root, "a2")
    compact_dataset(root)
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
    for change, message in [({"shape": "sphere"}, "line 2: unknown shape 'sphere'"),
                            ({"file": "parts/gone.parquet"}, "gone.parquet .*no such file"),
                            ({"file": "a2.txt"}, "line 2: file must be a .csv or .parquet"),
                            ({"n_samples": 9}, "motion 'a2' has 5 rows, the index says 9")]:
        index.write_text(lines[0] + "\n" + json.dumps({**rec, **change}) + "\n")
        with pytest.raises(DatasetError, match=message):
            load_dataset(root)
    index.write_text("\n".join(lines) + "\n")
    samples = root / "samples.parquet"
    data = samples.read_bytes()
    samples.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="samples.parquet: cannot be read as Parquet"):
        load_dataset(root)
    import pyarrow as pa
    import pyarrow.parquet as pq

    samples.write_bytes(data)
    table = pq.read_table(samples)
    pq.write_table(table.drop_columns(["vz"]), samples)
    with pytest.raises(DatasetError, match="samples.parquet: missing column.s. vz"):
        load_dataset(root)
    t = table.column("t").to_numpy().copy()
    t[3] = t[2]
    pq.write_table(table.set_column(1, "t", pa.array(t)), samples)
    with pytest.raises(DatasetError, match="samples.parquet row 3: time does not increase "
                                           "\\(motion 'a1'\\)"):
        load_dataset(root)


def test_bad_version_1_csvs_name_the_file_and_line(tmp_path):
    root = _v1(tmp_path / "v1")
    csv = root / "motions/c1.csv"
    rows = _V1_CSV["c1"].split("\n")
    for text, message in [
        ("\n".join(rows[:2] + ["0.5,1,2,x,4,5,6,"] + rows[2:]), r"c1.csv line 3: not a number"),
        ("\n".join(rows[:2] + ["0.5,1,2"] + rows[2:]), r"c1.csv line 3: expected 8 cells, got 3"),
        ("\n".join(rows[:2] + ["0.07,1,2,3,4,inf,6,"] + rows[2:]),
         r"c1.csv line 3: values must be finite"),
        ("\n".join(rows[:3] + [rows[1]] + rows[3:]), r"c1.csv line 4: time does not increase"),
        ("t,vx,vy\n" + "\n".join(rows[1:]), "c1.csv line 1: header"),
    ]:
        csv.write_text(text)
        with pytest.raises(DatasetError, match=message):
            load_dataset(root)
    csv.unlink()
    with pytest.raises(DatasetError, match="c1.csv .motions.jsonl line 1.: no such file"):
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
