"""The command line as a user meets it: help with defaults, usage errors, errors on stderr."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from autocomplete3d import cli
from autocomplete3d.logs import write_log


def _subparsers(parser: argparse.ArgumentParser, prefix=()):
    """``(words, parser)`` of every subcommand, nested ones (``dataset generate``) included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from _subparsers(sub, (*prefix, name))


SUBCOMMANDS = [words for words, _ in _subparsers(cli.build_parser())]


def _help(words) -> str:
    parser = dict(_subparsers(cli.build_parser()))[tuple(words)]
    return " ".join(parser.format_help().split())  # unwrapped


def test_every_subcommand_is_there():
    assert set(SUBCOMMANDS) >= {("dataset",), ("dataset", "generate"), ("fly",), ("predict",),
                                ("complete",), ("train",), ("demo",), ("study",)}


@pytest.mark.parametrize("words", SUBCOMMANDS, ids=" ".join)
def test_help_shows_every_default(words):
    """Every option with a default to show has it in its help line."""
    parser = dict(_subparsers(cli.build_parser()))[tuple(words)]
    text = _help(words)
    shown = 0
    for action in parser._actions:
        if (action.default is None or action.default is False
                or action.default == argparse.SUPPRESS or not action.option_strings):
            continue
        assert action.help, f"{words} {action.option_strings[0]} has no help"
        assert f"(default: {action.default})" in text, (words, action.option_strings)
        shown += 1
    assert shown or words in {("dataset",), ("dataset", "export")}  # no option with a default


def test_help_names_the_defaults_a_user_asks_for():
    fly = _help(["fly"])
    assert "--port PORT port on 127.0.0.1 (default: 8765)" in fly
    assert "--seed SEED seed of the scene (default: 0)" in fly
    assert "--primitives PRIMITIVES primitives in the scene (default: 3)" in fly
    assert "(default: (1.0, 1.25))" in _help(["dataset", "generate"])
    assert "(default: None)" not in fly


def test_dataset_says_what_it_does_and_demo_has_a_description():
    parser = dict(_subparsers(cli.build_parser()))
    top = " ".join(cli.build_parser().format_help().split())
    assert "inspect" not in top and "inspect" not in _help(["dataset"])
    assert "generate datasets" in top
    assert parser[("demo",)].description and "autopilot" in parser[("demo",)].description
    assert all(parser[w].description for w in SUBCOMMANDS), [
        w for w in SUBCOMMANDS if not parser[w].description]


@pytest.mark.parametrize("argv, option", [
    (["dataset", "generate", "--n", "3", "--out", "D", "--revolutions", "-1", "1"],
     "--revolutions"),
    (["dataset", "generate", "--n", "0", "--out", "D"], "--n"),
    (["dataset", "generate", "--n", "2", "--out", "D", "--workers", "-2"], "--workers"),
    (["complete", "--revolutions", "-1", "x.csv"], "--revolutions"),
    (["complete", "--revolutions", "nan", "x.csv"], "--revolutions"),
    (["complete", "--revolutions", "101", "x.csv"], "--revolutions"),
    (["predict", "--workers", "0", "x.csv"], "--workers"),
    (["fly", "--port", "0"], "--port"),
    (["fly", "--port", "70000"], "--port"),
    (["fly", "--dead-zone", "0.5"], "--dead-zone"),
    (["fly", "--sim-rate-hz", "0"], "--sim-rate-hz"),
    (["fly", "--primitives", "two"], "--primitives"),
    (["fly", "--max-speed-mps", "-1"], "--max-speed-mps"),
    (["demo", "--port", "-5"], "--port"),
    (["train", "--data", "D", "--out", "M", "--epochs", "0"], "--epochs"),
    (["study", "--pilots", "0", "--out", "D"], "--pilots"),
    (["study", "--trials", "1.5", "--out", "D"], "--trials"),
    (["study", "--threshold", "0.2", "--out", "D"], "--threshold"),
    (["study", "--scene-centre", "-0.1", "--out", "D"], "--scene-centre"),
    (["study", "plan", "D", "--participant", "P", "--index", "-1"], "--index"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_bad_numbers_are_usage_errors(argv, option, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written, wherever it would go
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert captured.out == ""
    assert err[0].startswith("usage: autocomplete3d")
    assert f"argument {option}" in err[-1] and "must be" in err[-1]
    assert list(tmp_path.iterdir()) == []


def test_number_types_accept_their_bounds():
    assert cli._number(float, above=0, at_most=100)("100") == 100.0
    assert cli._number(int, at_least=0)("0") == 0
    with pytest.raises(argparse.ArgumentTypeError, match=r"must be a number >= 0 and < 0.5"):
        cli._number(float, at_least=0, below=0.5)("inf")
    assert cli.build_parser().parse_args(["complete", "--revolutions", "2.5", "f"]
                                         ).revolutions == 2.5


def _orbit_log(path):
    t = np.linspace(0.0, 25.0, 300)
    a = 0.18 * t
    x = np.column_stack([4 * np.cos(a), 4 * np.sin(a), 0.02 * t])
    write_log(path, t, x + np.random.default_rng(0).normal(scale=0.02, size=x.shape),
              ("t", "x", "y", "z"))
    return str(path)


def test_table_errors_go_to_stderr(tmp_path, capsys):
    good = _orbit_log(tmp_path / "good.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n1,2,3\n")
    status = cli.main(["complete", "--shape", "cylinder", good, str(bad), good])
    captured = capsys.readouterr()
    out = captured.out.strip().splitlines()
    assert status == 1
    assert out[0].split()[:2] == ["file", "shape"]
    assert len(out) == 3 and all(line.startswith(good) for line in out[1:])
    err = captured.err.strip().splitlines()
    assert err == [f"{bad}: error: {bad}: missing column(s) z; expected header t,x,y,z "
                   "(found t,x,y)"]


def test_json_errors_stay_in_the_stream(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n1,2,3\n")
    assert cli.main(["complete", "--json", "--shape", "cylinder", str(bad)]) == 1
    captured = capsys.readouterr()
    assert captured.err == "" and '"error"' in captured.out



def _predict_rows(argv, capsys) -> list[str]:
    status = cli.main(["predict", "--workers", "1", *argv])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return captured.out.strip().splitlines()


def test_a_row_without_a_decision_shows_no_probabilities(tmp_path, capsys):
    """Three rows of a straight line never reach a change point: the table says so instead
    of the near-certain box that classifying those three samples gives."""
    import json

    line = tmp_path / "line.csv"
    line.write_text("t,vx,vy,vz\n0,1,0,0\n0.1,1,0,0\n0.2,1,0,0\n")
    header, row = _predict_rows([str(line)], capsys)
    assert header.split()[-1] == "note"
    words = row.split()
    assert words[:8] == [str(line), "(abstain)", "-", "-", "-", "-", "0", "no"]
    assert row.endswith("no decision: too few change points")
    # The JSON line's contract is unchanged: the samples seen so far, classified at once.
    obj = json.loads(_predict_rows(["--json", str(line)], capsys)[0])
    assert set(obj) == {"file", "label", "probabilities", "decided_at", "change_points"}
    assert obj["label"] is None and max(obj["probabilities"].values()) > 0.9


def test_abstentions_are_told_apart_by_code():
    from autocomplete3d.predict_logs import Abstention, abstention
    from autocomplete3d.recognise import RecognitionResult
    from autocomplete3d.types import Shape

    def result(label, probs):
        return RecognitionResult(label=label, probabilities=probs, decided_at=None,
                                 change_points=(3, 9))

    assert abstention(result(None, None)) is Abstention.NO_DECISION
    assert abstention(result(None, np.array([0.5, 0.4, 0.1]))) is Abstention.UNSURE
    assert abstention(result(Shape.BOX, np.array([0.0, 0.05, 0.95]))) is None


def test_an_unsure_row_keeps_its_last_decision(sim_flights, tiny_model_dir, tmp_path, capsys):
    """A log the recogniser decided on without committing shows the last decision's
    probabilities (all below the threshold) and says that none reached it."""
    from autocomplete3d.logs import VELOCITY_COLUMNS
    from autocomplete3d.predict_logs import Abstention

    paths = []
    for i, f in enumerate(sim_flights):
        paths.append(str(tmp_path / f"flight{i}.csv"))
        write_log(paths[-1], f.t, f.command_world, VELOCITY_COLUMNS)
    rows = _predict_rows(["--model", str(tiny_model_dir), *paths], capsys)[1:]
    unsure = [r for r in rows if "(abstain)" in r]
    assert unsure, "the tiny model committed on every flight"  # it is near uniform on all 6
    for row in unsure:
        assert row.endswith(Abstention.UNSURE.value)
        probs = [float(w) for w in row.split()[2:5]]
        assert max(probs) < 0.9 and sum(probs) == pytest.approx(1.0, abs=2e-3)
