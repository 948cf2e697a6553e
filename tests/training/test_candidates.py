"""Training candidates: the thesis configuration, one command for all, reruns skip."""

from __future__ import annotations

import json

import pytest
from synthetic_orbits import write_dataset

from autocomplete3d.training.candidates import CANDIDATES, main, train_candidates
from autocomplete3d.training.prepare import PrefixConfig
from autocomplete3d.training.train import TrainConfig

SMALL = dict(
    epochs=1, patience=1, length=64, conv_channels=8, hidden_size=8, batch_size=32,
    workers=1, prefixes=PrefixConfig(detectors=("thesis",), max_changepoints=2, n_random=0),
)  # fmt: skip


def test_thesis_configuration():
    cfg = TrainConfig.thesis()
    assert (cfg.augment, cfg.normalise, cfg.resampling, cfg.channels) == (
        False, False, "paa", "velocity",
    )  # fmt: skip
    assert cfg.prefixes.detectors == ("thesis",) and cfg.prefixes.n_random == 0
    assert cfg.conv_channels == TrainConfig().conv_channels  # same network as the default
    assert TrainConfig.thesis(epochs=3).epochs == 3


def test_every_candidate_is_a_valid_config():
    for name, make in CANDIDATES.items():
        assert isinstance(make(), TrainConfig), name
    assert CANDIDATES["axis"]().feature_config().n_channels == 8


def test_trains_into_named_dirs_and_reruns_skip(tmp_path, capsys):
    data = write_dataset(tmp_path / "data", n_pilots=6, per_pilot=4)
    dirs = train_candidates(data, tmp_path / "c", ["thesis", "axis"], False, SMALL)
    assert set(dirs) == {"thesis", "axis"}
    meta = json.loads((dirs["axis"] / "model.json").read_text())
    assert meta["network"]["in_channels"] == 8
    assert json.loads((dirs["thesis"] / "model.json").read_text())["params"]["augment"] is False
    stamp = (dirs["axis"] / "model.pt").stat().st_mtime_ns
    assert main(["--data", str(data), "--out", str(tmp_path / "c"), "--only", "axis"]) == 0
    assert (dirs["axis"] / "model.pt").stat().st_mtime_ns == stamp  # not retrained
    assert "axis" in capsys.readouterr().out


def test_unknown_candidate_is_a_one_line_error(tmp_path, capsys):
    assert main(["--data", str(tmp_path), "--out", str(tmp_path / "c"), "--only", "nope"]) == 1
    out = capsys.readouterr().out
    assert "nope" in out and out.count("\n") == 1
    with pytest.raises(ValueError, match="unknown candidates"):
        train_candidates(tmp_path, tmp_path / "c", ["nope"])
