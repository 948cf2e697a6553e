"""train(): held-out pilots, report files, provenance, metrics that a reloaded model
reproduces; the ``autocomplete3d train`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_orbits import TINY_TRAIN, write_dataset

from autocomplete3d.classify.classifier import MotionClassifier
from autocomplete3d.cli import main
from autocomplete3d.dataset.io import load_dataset, split_by_pilot
from autocomplete3d.training.prepare import examples_from_motions
from autocomplete3d.training.report import classification_metrics, expected_calibration_error
from autocomplete3d.training.train import TrainConfig, ablation_configs, train

TINY = TINY_TRAIN


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("ds") / "data", n_pilots=6, per_pilot=6)


@pytest.fixture(scope="module")
def result(data_dir, tmp_path_factory):
    return train(data_dir, tmp_path_factory.mktemp("out") / "model", TrainConfig(**TINY))


def test_writes_model_and_report(result):
    names = {p.name for p in result.model_dir.iterdir()}
    assert names >= {"model.json", "model.pt", "model.onnx", "metrics.json",
                     "learning_curves.png", "confusion_matrix.png"}  # fmt: skip
    for png in (result.learning_curves_path, result.confusion_matrix_path):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_metrics_are_on_held_out_pilots(result, data_dir):
    m = json.loads(result.metrics_path.read_text())
    split = m["data"]["split"]
    train_p, val_p, test_p = (set(split[k]["pilots"]) for k in ("train", "validation", "test"))
    assert test_p and not (test_p & train_p) and not (test_p & val_p) and not (train_p & val_p)
    assert m["data"]["source"] == "simulated pilots"
    assert m["data"]["seed"] == 0 and m["data"]["size"] == 36
    assert "held-out" in m["evaluated_on"]
    for key in ("accuracy", "macro_f1", "ece"):
        assert 0.0 <= m[key] <= 1.0
    assert set(m["per_class"]) == {"cylinder", "cone", "box"}
    for v in m["per_class"].values():
        assert set(v) == {"precision", "recall", "f1", "support"}
    assert np.asarray(m["confusion"]).sum() == split["test"]["motions"]
    assert "thesis" in m["changepoint_prefixes"]


def test_reloaded_model_reproduces_the_metrics(result, data_dir):
    cfg = TrainConfig(**TINY)
    clf = MotionClassifier.load(result.model_dir)
    _, _, test = split_by_pilot(load_dataset(data_dir).motions, cfg.split, seed=cfg.seed)
    ex = examples_from_motions(test, cfg.prefixes, seed=cfg.seed + 2)
    whole = np.asarray(ex.kinds) == "whole"
    proba = clf.predict_proba([s for s, w in zip(ex.sequences, whole, strict=True) if w])
    again = classification_metrics(ex.labels[whole], proba)
    assert again["accuracy"] == pytest.approx(result.metrics["accuracy"])
    assert again["ece"] == pytest.approx(result.metrics["ece"], abs=1e-6)


def test_provenance_beside_the_weights(result):
    meta = json.loads((result.model_dir / "model.json").read_text())
    prov = meta["provenance"]
    assert prov["data"]["seed"] == 0 and prov["data"]["size"] == 36
    assert prov["data"]["source"] == "simulated pilots"
    assert prov["settings"]["epochs"] == TINY["epochs"]
    assert prov["metrics"]["whole_motion_accuracy"] == pytest.approx(result.accuracy)
    assert prov["version"] == meta["version"]


def test_cli_train_quick(data_dir, tmp_path, capsys):
    out = tmp_path / "cli_model"
    code = main(["train", "--data", str(data_dir), "--out", str(out), "--quick",
                 "--epochs", "1", "--seed", "1"])  # fmt: skip
    assert code == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["provenance"]["settings"]["seed"] == 1
    assert meta["provenance"]["settings"]["epochs"] == 1
    assert len(meta["history"]) == 1
    assert "whole-motion accuracy" in capsys.readouterr().out


def test_cli_train_bad_data(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "m")]) == 2
    assert "nope" in capsys.readouterr().err


def test_ablation_variants():
    v = ablation_configs(TrainConfig(**TINY))
    assert {k: (c.normalise, c.augment) for k, c in v.items()} == {
        "none": (False, False), "normalise": (True, False),
        "augment": (False, True), "both": (True, True),
    }  # fmt: skip


def test_ece_of_perfectly_calibrated_and_overconfident():
    y = np.array([0, 0, 1, 1])
    sure_right = np.eye(3)[y]
    assert expected_calibration_error(sure_right, y) == pytest.approx(0.0)
    sure_wrong = np.eye(3)[[1, 1, 0, 0]]
    assert expected_calibration_error(sure_wrong, y) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs, word",
    [({"epochs": 0}, "epochs"), ({"split": (0.5, 0.5, 0.0)}, "split"),
     ({"resampling": "fft"}, "resampling"), ({"max_motions": 1}, "max_motions"),
     ({"lr": -1.0}, "lr")],
)  # fmt: skip
def test_config_rejects_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        TrainConfig(**kwargs)


def test_families_filter_what_is_trained_on(data_dir, tmp_path):
    # the synthetic dataset's motions carry no family: they are the project's own pilots
    with pytest.raises(ValueError, match="no motions of the families human"):
        train(data_dir, tmp_path / "m", TrainConfig(**TINY, families=("human",)))
    res = train(data_dir, tmp_path / "m2", TrainConfig(**TINY, families=("project",)))
    assert list(res.classifier.provenance_["settings"]["families"]) == ["project"]
    with pytest.raises(ValueError, match="families"):
        TrainConfig(families=())


def test_cli_train_channels_and_families(data_dir, tmp_path):
    out = tmp_path / "cli_fam"
    code = main(["train", "--data", str(data_dir), "--out", str(out), "--quick", "--epochs",
                 "1", "--channels", "axis", "--families", "project"])  # fmt: skip
    assert code == 0
    settings = json.loads((out / "model.json").read_text())["provenance"]["settings"]
    assert settings["channels"] == "axis" and settings["families"] == ["project"]
