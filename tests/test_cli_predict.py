"""`autocomplete3d predict`: the exact JSON-lines contract, bad files, exit status."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from autocomplete3d.logs import VELOCITY_COLUMNS, write_log

BAD_FILES = {
    "empty.csv": "",
    "header_only.csv": "t,vx,vy,vz\n",
    "missing_column.csv": "t,vx,vy\n0,1,0\n1,1,0\n",
    "non_numeric.csv": "t,vx,vy,vz\n0,1,0,0\n1,x,0,0\n",
    "nan.csv": "t,vx,vy,vz\n0,1,0,0\n1,nan,0,0\n",
    "time_backwards.csv": "t,vx,vy,vz\n0,1,0,0\n1,1,0,0\n0.5,1,0,0\n",
    "one_row.csv": "t,vx,vy,vz\n0,1,0,0\n",
}


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "autocomplete3d", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def good_logs(sim_flights, tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    paths = []
    for i, f in enumerate(sim_flights[:3]):
        p = d / f"flight_{i}_{f.task.primitive.kind.value}.csv"
        write_log(p, f.t, f.command_world, VELOCITY_COLUMNS)
        paths.append(str(p))
    return paths


def test_json_contract_in_input_order(good_logs, tiny_model_dir):
    res = run_cli("predict", "--json", "--model", str(tiny_model_dir), *good_logs)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert len(lines) == len(good_logs)
    for path, line in zip(good_logs, lines, strict=True):
        obj = json.loads(line)
        assert set(obj) == {"file", "label", "probabilities", "decided_at", "change_points"}
        assert obj["file"] == path
        assert obj["label"] in (None, "cylinder", "cone", "box")
        assert set(obj["probabilities"]) == {"cylinder", "cone", "box"}
        assert abs(sum(obj["probabilities"].values()) - 1.0) < 1e-4
        assert all(isinstance(i, int) for i in obj["change_points"])
        assert obj["change_points"] == sorted(obj["change_points"])
        assert len(obj["change_points"]) >= 2  # one revolution
        if obj["label"] is None:
            assert obj["decided_at"] is None
        else:
            assert obj["decided_at"] >= obj["change_points"][1]


def test_whole_classifies_entire_motion(good_logs, tiny_model_dir):
    res = run_cli("predict", "--json", "--whole", "--model", str(tiny_model_dir), good_logs[0])
    assert res.returncode == 0, res.stderr
    obj = json.loads(res.stdout)
    probs = obj["probabilities"]
    assert obj["label"] == max(probs, key=probs.get)
    n_rows = sum(1 for _ in open(good_logs[0])) - 1
    assert obj["decided_at"] == n_rows - 1


def test_bad_files_give_error_lines_and_status_1(good_logs, tiny_model_dir, tmp_path):
    paths = []
    for name, text in BAD_FILES.items():
        p = tmp_path / name
        p.write_text(text)
        paths.append(str(p))
    missing = str(tmp_path / "does_not_exist.csv")
    files = [good_logs[0], *paths, missing, good_logs[1]]
    res = run_cli("predict", "--json", "--model", str(tiny_model_dir), *files)
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    lines = [json.loads(x) for x in res.stdout.strip().splitlines()]
    assert [x["file"] for x in lines] == files
    assert "label" in lines[0] and "label" in lines[-1]  # good files still processed
    for obj in lines[1:-1]:
        assert set(obj) == {"file", "error"}
        assert obj["error"] and "\n" not in obj["error"]
    errors = {x["file"]: x["error"] for x in lines[1:-1]}
    assert "empty" in errors[str(tmp_path / "empty.csv")]
    assert "missing column" in errors[str(tmp_path / "missing_column.csv")]
    assert "not finite" in errors[str(tmp_path / "nan.csv")]
    assert "no such file" in errors[missing]


def test_table_output(good_logs, tiny_model_dir):
    res = run_cli("predict", "--model", str(tiny_model_dir), good_logs[0])
    assert res.returncode == 0, res.stderr
    header, row = res.stdout.strip().splitlines()
    assert header.split()[:2] == ["file", "label"]
    assert row.startswith(good_logs[0])


def test_results_are_the_streaming_recognisers(good_logs, tiny_model_dir):
    """The command batches its work across files; each line is still what streaming the
    file through a :class:`Recogniser` gives."""
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.logs import read_velocity_log
    from autocomplete3d.recognise import RecogniserConfig, recognise

    files = [*good_logs, good_logs[0]]
    res = run_cli("predict", "--json", "--model", str(tiny_model_dir), *files)
    assert res.returncode == 0, res.stderr
    clf = MotionClassifier.load(tiny_model_dir)
    for path, line in zip(files, res.stdout.strip().splitlines(), strict=True):
        obj = json.loads(line)
        log = read_velocity_log(path)
        ref = recognise(log.t, log.values, clf, RecogniserConfig())
        assert obj["change_points"] == list(ref.change_points)
        assert obj["decided_at"] == ref.decided_at
        assert obj["label"] == (None if ref.label is None else ref.label.value)
        if ref.probabilities is not None:
            got = [obj["probabilities"][k] for k in ("cylinder", "cone", "box")]
            assert got == pytest.approx(ref.probabilities.tolist(), abs=2e-6)


@pytest.mark.parametrize("workers", [1, 2])
def test_chunks_keep_input_order_and_errors(workers):
    from autocomplete3d.per_file import results_per_chunk

    def load(path: str) -> str:
        if path.startswith("bad"):
            raise ValueError(f"{path}: unusable")
        return path

    def handle_many(items: list[str]) -> list[dict]:
        if "boom" in items and len(items) > 1:
            raise ValueError("one of them")  # found again one by one
        if items == ["boom"]:
            raise ValueError("boom: cannot be classified")
        return [{"value": s.upper()} for s in items]

    files = ["a", "bad1", "b", "boom", "c", "bad2", "d"]
    shown = list(results_per_chunk(files, load, handle_many, chunk=3, workers=workers))
    assert [r["file"] for r in shown] == files
    assert [r.get("value") for r in shown] == ["A", None, "B", None, "C", None, "D"]
    assert shown[3]["error"] == "boom: cannot be classified"
    assert shown[1]["error"] == "bad1: unusable"


@pytest.mark.parametrize("as_json", [True, False])
def test_worker_processes_give_the_one_process_output(good_logs, tiny_model_dir, tmp_path, as_json):
    """Enough files for two workers, a bad one in the middle: the same bytes as one
    process (order, error line, status 1, the table header once)."""
    from autocomplete3d.predict_logs import PREDICT_LEAST

    bad = tmp_path / "bad.csv"
    bad.write_text(BAD_FILES["non_numeric.csv"])
    half = (good_logs * PREDICT_LEAST)[:PREDICT_LEAST]
    files = [*half, str(bad), *half]
    fmt = ["--json"] if as_json else []
    args = ["predict", *fmt, "--model", str(tiny_model_dir), *files]
    one = run_cli(*args, "--workers", "1")
    two = run_cli(*args, "--workers", "2")
    assert one.returncode == two.returncode == 1
    assert "Traceback" not in two.stderr
    assert two.stdout == one.stdout and two.stderr == one.stderr
    lines = two.stdout.strip().splitlines()
    assert len(lines) == len(files) + (0 if as_json else 1 - 1)  # table: header, error on stderr
    if not as_json:
        err = two.stderr.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"{bad}: error: ")
    if as_json:
        assert json.loads(lines[len(half)]) == {
            "file": str(bad), "error": json.loads(lines[len(half)])["error"]}


def test_workers_must_be_positive(good_logs):
    res = run_cli("predict", "--workers", "0", good_logs[0])
    assert res.returncode == 2
    assert "positive integer" in res.stderr
