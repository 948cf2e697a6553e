"""MotionClassifier: training lowers the loss, calibrated probabilities, ONNX == torch,
save/load round trip, torch-free loading, input validation."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from autocomplete3d.classify.classifier import (
    MotionClassifier,
    encode_labels,
    fit_temperature,
    softmax,
)
from autocomplete3d.classify.features import FeatureConfig
from autocomplete3d.types import SHAPE_NAMES, Shape


def orbit(kind: int, rng: np.random.Generator) -> np.ndarray:
    """Noisy velocity commands of a circle (0), a shrinking climbing circle (1) or a square (2)."""
    rate = rng.uniform(10, 30)
    speed = rng.uniform(0.5, 2.0)
    turns = rng.uniform(0.6, 1.5)
    m = int(turns * 2 * np.pi * rng.uniform(2, 6) / speed * rate)
    s = np.linspace(0, turns * 2 * np.pi, max(m, 20))
    if kind == 2:
        heading = (np.floor((s + np.pi / 4) / (np.pi / 2)) % 4) * np.pi / 2 + np.pi / 2
        gain, vz = np.ones_like(s), rng.uniform(-0.2, 0.2)
    else:
        heading = s + np.pi / 2
        gain = 1 - 0.5 * s / s[-1] if kind == 1 else np.ones_like(s)
        vz = 0.4 if kind == 1 else rng.uniform(-0.2, 0.2)
    heading = rng.choice([-1, 1]) * heading + rng.uniform(0, 2 * np.pi)
    v = np.column_stack([np.cos(heading) * gain, np.sin(heading) * gain, np.full(len(s), vz)])
    return speed * v + rng.normal(0, 0.05 * speed, v.shape)


def dataset(n: int, seed: int):
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 3
    return [orbit(int(k), rng) for k in y], y


SMALL = dict(
    feature_config=FeatureConfig(length=64),
    conv_channels=8,
    hidden_size=8,
    epochs=6,
    batch_size=16,
    lr=1e-2,
    patience=6,
    seed=0,
)


@pytest.fixture(scope="module")
def fitted():
    X, y = dataset(90, 0)
    Xv, yv = dataset(30, 1)
    return MotionClassifier(**SMALL).fit(X, y, Xv, yv)


def test_training_lowers_the_loss_and_learns(fitted):
    hist = fitted.history_
    assert hist[0]["epoch"] == 1 and len(hist) <= SMALL["epochs"]
    assert min(h["train_loss"] for h in hist) < 0.7 * hist[0]["train_loss"]
    assert min(h["val_loss"] for h in hist) < hist[0]["val_loss"]
    Xt, yt = dataset(60, 2)
    assert np.mean(fitted.predict(Xt) == np.asarray(SHAPE_NAMES)[yt]) > 0.8


def test_fitted_attributes(fitted):
    assert list(fitted.classes_) == list(SHAPE_NAMES)
    assert 0.2 <= fitted.temperature_ <= 10.0
    best = min(fitted.history_, key=lambda h: h["val_loss"])
    assert fitted.best_epoch_ == best["epoch"]
    assert fitted.n_parameters_ > 0


def test_probabilities_are_calibrated_rows(fitted):
    X, _ = dataset(12, 3)
    p = fitted.predict_proba(X)
    assert p.shape == (12, 3)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-9)
    assert np.all(p >= 0)
    logits = fitted.logits_from_features(fitted.transform(X))
    np.testing.assert_allclose(p, softmax(logits, fitted.temperature_), atol=1e-12)


def test_single_motion_and_variable_lengths(fitted):
    X, _ = dataset(3, 4)
    batch = fitted.predict_proba(X)
    for i, v in enumerate(X):
        np.testing.assert_allclose(fitted.predict_proba(v)[0], batch[i], atol=1e-6)


def test_onnx_matches_torch(fitted):
    X, _ = dataset(9, 5)
    p_onnx = fitted.predict_proba(X, backend="onnx")
    p_torch = fitted.predict_proba(X, backend="torch")
    np.testing.assert_allclose(p_onnx, p_torch, atol=1e-5)


def test_save_load_round_trip(fitted, tmp_path):
    X, _ = dataset(9, 6)
    fitted.provenance_ = {"data": {"seed": 11, "size": 120}}
    out = fitted.save(tmp_path / "model")
    assert {p.name for p in out.iterdir()} >= {"model.json", "model.pt", "model.onnx"}
    meta = json.loads((out / "model.json").read_text())
    assert meta["provenance"]["data"]["seed"] == 11
    assert meta["temperature"] == pytest.approx(fitted.temperature_)
    p = fitted.predict_proba(X)
    for backend in ("auto", "onnx", "torch"):
        loaded = MotionClassifier.load(out, backend=backend)
        np.testing.assert_allclose(loaded.predict_proba(X), p, atol=1e-5)
        assert loaded.provenance_ == fitted.provenance_
    # a loaded ONNX model can be saved again (weights come from model.pt)
    again = MotionClassifier.load(out).save(tmp_path / "again")
    np.testing.assert_allclose(MotionClassifier.load(again).predict_proba(X), p, atol=1e-5)


def test_load_does_not_import_torch(fitted, tmp_path):
    out = fitted.save(tmp_path / "model")
    code = (
        "import sys, numpy as np\n"
        "from autocomplete3d.classify.classifier import MotionClassifier\n"
        f"clf = MotionClassifier.load({str(out)!r})\n"
        "p = clf.predict_proba(np.tile([1.0, 0.0, 0.0], (50, 1)))\n"
        "assert p.shape == (1, 3)\n"
        "print('torch' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"


def test_fit_is_seeded():
    X, y = dataset(30, 7)
    kw = dict(SMALL, epochs=2)
    a = MotionClassifier(**kw).fit(X, y)
    b = MotionClassifier(**kw).fit(X, y)
    np.testing.assert_allclose(a.predict_proba(X[:5]), b.predict_proba(X[:5]), atol=1e-6)
    assert a.history_ == b.history_


def test_encode_labels():
    np.testing.assert_array_equal(encode_labels([Shape.BOX, "cone", 0, "CYLINDER"]), [2, 1, 0, 0])
    with pytest.raises(ValueError, match="sphere"):
        encode_labels(["sphere"])
    with pytest.raises(ValueError, match="class indices"):
        encode_labels([3])


def test_fit_temperature_recovers_a_known_temperature():
    rng = np.random.default_rng(0)
    logits = rng.normal(0, 3, (4000, 3))
    true_t = 2.5
    p = softmax(logits, true_t)
    labels = np.array([rng.choice(3, p=row) for row in p])
    assert fit_temperature(logits, labels) == pytest.approx(true_t, rel=0.1)


def test_bad_inputs(fitted, tmp_path):
    X, y = dataset(6, 8)
    with pytest.raises(ValueError, match="not fitted"):
        MotionClassifier().predict_proba(X)
    with pytest.raises(ValueError, match="labels"):
        MotionClassifier(**SMALL).fit(X, y[:4])
    with pytest.raises(ValueError, match="epochs"):
        MotionClassifier(epochs=0).fit(X, y)
    with pytest.raises(ValueError, match="backend"):
        MotionClassifier(backend="tensorflow").fit(X, y)
    with pytest.raises(ValueError, match=r"\(m, 3\)"):
        fitted.predict_proba(np.zeros((5, 4)))
    with pytest.raises(ValueError, match="no model"):
        MotionClassifier.load(tmp_path / "missing")


def test_shipped_model_loads_offline_with_provenance():
    code = (
        "import sys, time, numpy as np\n"
        "from autocomplete3d.classify.classifier import load_default\n"
        "clf = load_default()\n"
        "p = clf.predict_proba([np.tile([1.0, 0.0, 0.1], (300, 1))])\n"
        "assert p.shape == (1, 3) and abs(p.sum() - 1) < 1e-9\n"
        "prov = clf.provenance_\n"
        "print('torch' in sys.modules, prov['data']['seed'], prov['data']['size'],\n"
        "      prov['data']['source'], prov['version'], 'whole_motion_accuracy' in prov['metrics'])\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    torch_loaded, seed, size, *rest = res.stdout.split()
    assert torch_loaded == "False"
    assert int(seed) >= 0 and int(size) > 0
    assert " ".join(rest[:2]) == "simulated pilots" and rest[-1] == "True"
    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR

    size_bytes = sum(p.stat().st_size for p in DEFAULT_MODEL_DIR.glob("model.*"))
    assert size_bytes < 1_000_000


def test_shipped_onnx_is_the_shipped_weights_with_2d_convolutions():
    """model.onnx is the export of model.pt as it is now (no stale file), with the 1-D
    convolutions as 2-D ones for ONNX Runtime's faster kernels."""
    import onnx

    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR, load_default

    graph = onnx.load(DEFAULT_MODEL_DIR / "model.onnx").graph
    convs = [n for n in graph.node if n.op_type == "Conv"]
    assert len(convs) == 4
    for node in convs:
        kernel = next(a for a in node.attribute if a.name == "kernel_shape")
        assert list(kernel.ints)[0] == 1 and len(kernel.ints) == 2
    clf = load_default()
    X, _ = dataset(6, 7)
    np.testing.assert_allclose(
        clf.predict_proba(X, backend="onnx"), clf.predict_proba(X, backend="torch"), atol=1e-5
    )
