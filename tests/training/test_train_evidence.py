"""Training the geometric-evidence combiner beside a model, on its held-out pilots."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_orbits import TINY_TRAIN, write_dataset

from autocomplete3d.classify.classifier import MotionClassifier
from autocomplete3d.dataset.io import load_dataset, split_by_pilot
from autocomplete3d.recognise import classify_whole
from autocomplete3d.training.evidence import main, train_evidence
from autocomplete3d.training.train import TrainConfig, train

TINY = dict(TINY_TRAIN, epochs=2, patience=2)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    data = write_dataset(tmp_path_factory.mktemp("ds") / "data", n_pilots=8, per_pilot=6)
    model = tmp_path_factory.mktemp("out") / "model"
    train(data, model, TrainConfig(**TINY))
    return data, model


def test_writes_the_combiner_with_held_out_metrics(trained):
    data, model = trained
    metrics = train_evidence(data, model, seed=3, progress=False)
    saved = json.loads((model / "evidence.json").read_text())
    assert saved["provenance"]["metrics"] == metrics
    assert "validation pilots" in saved["provenance"]["fitted_on"]
    assert saved["provenance"]["data"]["source"] == "simulated pilots"
    test = split_by_pilot(load_dataset(data).motions, seed=3)[2]
    assert metrics["all"]["n"] == len(test)
    for key in ("network_accuracy", "combined_accuracy"):
        assert 0.0 <= metrics["all"][key] <= 1.0
    # The reloaded model carries it, and whole-motion classification with times uses it.
    clf = MotionClassifier.load(model)
    assert clf.evidence_ is not None
    m = test[0]
    net = classify_whole(m.velocity, clf)
    both = classify_whole(m.velocity, clf, t=m.t)
    assert both.shape == (3,) and abs(both.sum() - 1.0) < 1e-9
    assert not np.allclose(net, both)


def test_refuses_a_split_that_is_not_the_models(trained, capsys):
    data, model = trained
    with pytest.raises(ValueError, match="test pilots are not the model's"):
        train_evidence(data, model, seed=4, progress=False)
    assert main(["--data", str(data), "--model", str(model), "--seed", "4"]) == 1
    assert "error:" in capsys.readouterr().err


def test_held_out_motions_are_the_test_pilots_of_the_style_asked():
    from types import SimpleNamespace

    from autocomplete3d.training.evidence import held_out_motions, pilot_style
    from autocomplete3d.types import SHAPES

    motions = [SimpleNamespace(pilot_id=f"p{k % 10}", id=k, shape=SHAPES[k % 3],
                               truth={"pilot": {"intermittent_s": 0.8 if k % 10 < 4 else 0.0}})
               for k in range(60)]
    test = split_by_pilot(motions, fractions=(0.7, 0.15, 0.15), seed=0)[2]
    assert [m.id for m in held_out_motions(motions)] == [m.id for m in test]
    steady = held_out_motions(motions, "steady")
    assert [m.id for m in steady] == [m.id for m in test if pilot_style(m) == "steady"]
    assert all(int(m.pilot_id[1:]) >= 4 for m in steady)
    assert pilot_style(SimpleNamespace(truth=None)) == "steady"
