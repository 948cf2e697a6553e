"""Classification metrics and the training report figures.

Metrics are pure NumPy: accuracy, per-class precision / recall / F1, macro F1, the
confusion matrix, negative log-likelihood and the expected calibration error (ECE, 15
equal-width confidence bins). Figures use matplotlib (imported lazily, Agg backend).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from autocomplete3d.types import SHAPE_NAMES


def confusion_matrix(y_true, y_pred, n_classes: int = len(SHAPE_NAMES)) -> np.ndarray:
    """``(k, k)`` counts: row = true class, column = predicted class."""
    y_true = np.asarray(y_true, dtype=np.int64)
    y_pred = np.asarray(y_pred, dtype=np.int64)
    if y_true.shape != y_pred.shape:
        raise ValueError(f"y_true {y_true.shape} and y_pred {y_pred.shape} differ in shape")
    cm = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(cm, (y_true, y_pred), 1)
    return cm


def expected_calibration_error(proba: np.ndarray, y_true, n_bins: int = 15) -> float:
    """ECE of the top-label confidence: sum over bins of |accuracy - confidence| x share."""
    proba = np.asarray(proba, dtype=float)
    y_true = np.asarray(y_true, dtype=np.int64)
    if len(y_true) == 0:
        return float("nan")
    conf = proba.max(axis=1)
    correct = proba.argmax(axis=1) == y_true
    bins = np.minimum((conf * n_bins).astype(int), n_bins - 1)
    ece = 0.0
    for b in range(n_bins):
        sel = bins == b
        if sel.any():
            ece += sel.mean() * abs(correct[sel].mean() - conf[sel].mean())
    return float(ece)


def classification_metrics(y_true, proba: np.ndarray, names: Sequence[str] = SHAPE_NAMES) -> dict:
    """Accuracy, per-class precision/recall/F1/support, macro F1, ECE, NLL and confusion.

    Parameters
    ----------
    y_true : array_like (k,)
        True class indices.
    proba : np.ndarray (k, c)
        Predicted probabilities.

    Returns
    -------
    dict
        JSON-ready; ``n`` is the number of examples.
    """
    y_true = np.asarray(y_true, dtype=np.int64)
    proba = np.asarray(proba, dtype=float)
    if proba.ndim != 2 or proba.shape != (len(y_true), len(names)):
        raise ValueError(f"proba must be ({len(y_true)}, {len(names)}), got {proba.shape}")
    if len(y_true) == 0:
        return {"n": 0}
    y_pred = proba.argmax(axis=1)
    cm = confusion_matrix(y_true, y_pred, len(names))
    per_class = {}
    f1s = []
    for k, name in enumerate(names):
        tp = cm[k, k]
        pred, true = cm[:, k].sum(), cm[k, :].sum()
        precision = tp / pred if pred else 0.0
        recall = tp / true if true else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        per_class[name] = {
            "precision": float(precision),
            "recall": float(recall),
            "f1": float(f1),
            "support": int(true),
        }
        if true:
            f1s.append(f1)
    p_true = np.clip(proba[np.arange(len(y_true)), y_true], 1e-12, None)
    return {
        "n": int(len(y_true)),
        "accuracy": float(np.mean(y_pred == y_true)),
        "macro_f1": float(np.mean(f1s)) if f1s else 0.0,
        "per_class": per_class,
        "ece": expected_calibration_error(proba, y_true),
        "nll": float(-np.mean(np.log(p_true))),
        "confusion": cm.tolist(),
    }


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_learning_curves(history: Sequence[dict], best_epoch: int, path: str | Path) -> Path:
    """Loss (train, validation) and accuracy per epoch, best epoch marked; PNG at ``path``."""
    plt = _pyplot()
    ep = [h["epoch"] for h in history]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    ax1.plot(ep, [h["train_loss"] for h in history], label="train (augmented)")
    ax1.plot(ep, [h["val_loss"] for h in history], label="validation pilots")
    ax1.set_xlabel("epoch")
    ax1.set_ylabel("cross-entropy")
    ax2.plot(ep, [h["train_accuracy"] for h in history], label="train (augmented)")
    ax2.plot(ep, [h["val_accuracy"] for h in history], label="validation pilots")
    ax2.set_xlabel("epoch")
    ax2.set_ylabel("accuracy")
    for ax in (ax1, ax2):
        ax.axvline(best_epoch, color="grey", ls="--", lw=1, label=f"kept: epoch {best_epoch}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Motion classifier learning curves (early stopping on validation loss)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_confusion(panels: Sequence[tuple[str, np.ndarray]], path: str | Path) -> Path:
    """Row-normalised confusion matrices with counts, one panel per ``(title, matrix)``."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.9), squeeze=False)
    for ax, (title, cm) in zip(axes[0], panels, strict=True):
        cm = np.asarray(cm)
        rows = cm.sum(axis=1, keepdims=True)
        norm = np.divide(cm, rows, out=np.zeros(cm.shape, dtype=float), where=rows > 0)
        ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                ax.text(
                    j, i, f"{norm[i, j]:.2f}\n({cm[i, j]})", ha="center", va="center",
                    color="white" if norm[i, j] > 0.5 else "black", fontsize=9,
                )  # fmt: skip
        ax.set_xticks(range(len(SHAPE_NAMES)), SHAPE_NAMES)
        ax.set_yticks(range(len(SHAPE_NAMES)), SHAPE_NAMES)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
