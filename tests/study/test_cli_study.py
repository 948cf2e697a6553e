"""The study command: argument shapes, errors, a tiny simulated study and analyze."""

from __future__ import annotations

import json

import pytest

from autocomplete3d.cli import build_parser, main


def test_run_and_analyze_both_parse():
    p = build_parser()
    a = p.parse_args(["study", "--pilots", "14", "--trials", "5", "--seed", "0", "--out", "D"])
    assert (a.action, a.pilots, a.trials, a.out, a.backend, a.workers) == (
        "run", 14, 5, "D", "local", 1)
    b = p.parse_args(["study", "analyze", "DIR"])
    assert (b.action, b.dir) == ("analyze", "DIR")
    c = p.parse_args(["study", "--backend", "ray", "--workers", "2", "--out", "D"])
    assert (c.backend, c.workers) == ("ray", 2)


def test_errors_are_one_line(tmp_path, capsys):
    assert main(["study"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["study", "analyze"]) == 2
    assert main(["study", "analyze", str(tmp_path)]) == 2
    assert "participants" in capsys.readouterr().err


def test_scene_centre_and_no_scene_centre_are_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "--out", str(tmp_path / "s"), "--scene-centre", "0.2",
              "--no-scene-centre"])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_plan_action_prints_a_participants_trials(tmp_path, capsys):
    assert main(["study", "plan", str(tmp_path), "--participant", "P01", "--index", "0",
                 "--trials", "3"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 3 and out[0].startswith("trial 1:")
    assert (tmp_path / "participants" / "P01" / "plan.json").exists()


@pytest.mark.slow
def test_tiny_simulated_study_writes_everything(tmp_path, tiny_model_dir, capsys):
    out = tmp_path / "study"
    code = main(["study", "--pilots", "1", "--trials", "1", "--seed", "3", "--out", str(out),
                 "--model", str(tiny_model_dir), "--no-progress"])
    assert code == 0
    for name in ("trials.csv", "summary.json", "report.md", "bars.png", "plan.json"):
        assert (out / name).exists(), name
    s = json.loads((out / "summary.json").read_text())
    assert s["trials"] == 2 and s["kind"] == "simulated"
    assert set(s["metrics"]) >= {"time_s", "distance_m", "smoothness_rad"}
    assert "study --pilots 1" in (out / "report.md").read_text()
