"""Motion classifier: fit / predict_proba / predict / save / load.

Input: velocity commands of whole or partial motions, ``(m, 3)`` world ENU m/s each, of
any length ``m``. Output: calibrated probabilities ``(b, 3)`` in :data:`types.SHAPES`
order (cylinder, cone, box).

Training (:meth:`MotionClassifier.fit`) is the thesis's recipe -- Adam, cross-entropy,
early stopping on the validation loss keeping the best weights -- plus train-time
augmentation (:mod:`.features`), class balancing and temperature scaling on the validation
set (the downstream recogniser abstains on low confidence, so probabilities must mean what
they say).

Inference runs the network exported to ONNX in ONNX Runtime (one thread by default) when
onnxruntime is installed, else PyTorch eager; both give the same probabilities to ~1e-6.
A saved model is a directory::

    model.json   format, package version, classes, feature/network/training settings,
                 temperature, learning history and provenance (data, metrics)
    model.pt     PyTorch state dict
    model.onnx   the same network for ONNX Runtime

:meth:`MotionClassifier.load` on the ONNX path never imports torch, so loading the shipped
model (:func:`load_default`) is fast.
"""

from __future__ import annotations

import copy
import io
import json
import math
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d import __version__
from autocomplete3d.classify.evidence import EvidenceCombiner
from autocomplete3d.classify.features import (
    AugmentConfig,
    FeatureConfig,
    as_motion_list,
    features,
)
from autocomplete3d.types import SHAPE_NAMES, SHAPES, Shape

#: Where the default model trained by ``autocomplete3d train`` ships inside the package.
DEFAULT_MODEL_DIR = Path(__file__).resolve().parent.parent / "models"

FORMAT = "autocomplete3d.motion_classifier"
FORMAT_VERSION = 1
BACKENDS: tuple[str, ...] = ("auto", "onnx", "torch")
_CHUNK = 512  # inference batch size


def encode_labels(y) -> np.ndarray:
    """Class indices ``(b,)`` of labels given as indices, :class:`Shape` or names."""
    out = []
    for i, label in enumerate(list(y)):
        if isinstance(label, Shape):
            out.append(SHAPES.index(label))
        elif isinstance(label, str):
            if label.lower() not in SHAPE_NAMES:
                raise ValueError(
                    f"label {i} is {label!r}; expected one of {', '.join(SHAPE_NAMES)}"
                )
            out.append(SHAPE_NAMES.index(label.lower()))
        elif isinstance(label, (int, np.integer)) and not isinstance(label, bool):
            if not 0 <= int(label) < len(SHAPES):
                raise ValueError(f"label {i} is {label!r}; class indices are 0..{len(SHAPES) - 1}")
            out.append(int(label))
        else:
            raise ValueError(f"label {i} is {label!r}; give a Shape, a shape name or an index")
    return np.asarray(out, dtype=np.int64)


def softmax(logits: np.ndarray, temperature: float = 1.0) -> np.ndarray:
    """Row-wise softmax of ``logits / temperature``."""
    z = np.asarray(logits, dtype=float) / temperature
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """Temperature ``T`` minimising the NLL of ``softmax(logits / T)`` (Guo et al. 2017)."""
    from scipy.optimize import minimize_scalar

    logits = np.asarray(logits, dtype=float)
    labels = np.asarray(labels, dtype=np.int64)
    if logits.shape[0] == 0:
        return 1.0

    def nll(log_t: float) -> float:
        p = softmax(logits, math.exp(log_t))
        return float(-np.mean(np.log(np.clip(p[np.arange(len(labels)), labels], 1e-12, None))))

    res = minimize_scalar(nll, bounds=(math.log(0.2), math.log(10.0)), method="bounded")
    return float(math.exp(res.x))


def _ort_session(model: bytes | str, threads: int):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    return ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])


def _have_onnxruntime() -> bool:
    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


def export_onnx(net, length: int, channels: int) -> bytes:
    """ONNX bytes of a :class:`MotionNet` in eval mode, dynamic batch axis, input ``x``
    (its convolutions exported as 2-D ones: :func:`network.conv_as_2d`)."""
    import torch

    from autocomplete3d.classify.network import conv_as_2d

    net = conv_as_2d(net)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            net,
            (torch.zeros(1, length, channels),),
            buf,
            input_names=["x"],
            output_names=["logits"],
            dynamic_axes={"x": {0: "batch"}, "logits": {0: "batch"}},
            opset_version=17,
            dynamo=False,
        )
    return buf.getvalue()


class MotionClassifier:
    """Recognise cylinder / cone / box orbits from (partial) velocity-command motions.

    Parameters
    ----------
    feature_config : FeatureConfig, optional
        Resampling, normalisation and channels (defaults: interpolate, normalise, kinematic).
    augment : bool
        Perturb every training motion afresh each epoch (:func:`features.augment`).
    augmentation : AugmentConfig, optional
        Augmentation ranges when ``augment`` (defaults when omitted).
    conv_channels, kernel_size, hidden_size, dropout
        Network sizes (:class:`network.NetworkConfig`).
    epochs : int
        Maximum number of epochs.
    batch_size : int
        Mini-batch size.
    lr : float
        Adam learning rate (halved when the validation loss stalls for 2 epochs).
    weight_decay : float
        Adam L2 penalty.
    patience : int
        Early stopping: stop after this many epochs without a lower validation loss.
    val_fraction : float
        Share of the training motions held out for validation when ``fit`` gets none.
    seed : int
        Seeds weights, shuffling, dropout and augmentation.
    threads : int, optional
        torch threads while fitting (the current setting when None). One by default: this
        small network gains nothing from a second thread, which also preparing the next
        epoch's augmented inputs uses.
    inference_threads : int
        ONNX Runtime intra-op threads.
    backend : {"auto", "onnx", "torch"}
        Inference engine; "auto" is ONNX Runtime when installed.
    progress : bool
        Show a tqdm bar over epochs while fitting.
    """

    def __init__(
        self,
        *,
        feature_config: FeatureConfig | None = None,
        augment: bool = True,
        augmentation: AugmentConfig | None = None,
        conv_channels: int = 32,
        kernel_size: int = 5,
        hidden_size: int = 48,
        dropout: float = 0.2,
        epochs: int = 30,
        batch_size: int = 128,
        lr: float = 3e-3,
        weight_decay: float = 1e-5,
        patience: int = 5,
        val_fraction: float = 0.15,
        seed: int = 0,
        threads: int | None = 1,
        inference_threads: int = 1,
        backend: str = "auto",
        progress: bool = False,
    ) -> None:
        self.feature_config = feature_config
        self.augment = augment
        self.augmentation = augmentation
        self.conv_channels = conv_channels
        self.kernel_size = kernel_size
        self.hidden_size = hidden_size
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.patience = patience
        self.val_fraction = val_fraction
        self.seed = seed
        self.threads = threads
        self.inference_threads = inference_threads
        self.backend = backend
        self.progress = progress
        self._network = None
        self._session = None
        self._source_dir: Path | None = None

    # ------------------------------------------------------------------ parameters
    _PARAMS = (
        "augment", "conv_channels", "kernel_size", "hidden_size", "dropout", "epochs",
        "batch_size", "lr", "weight_decay", "patience", "val_fraction", "seed", "threads",
        "inference_threads", "backend", "progress",
    )  # fmt: skip

    def get_params(self) -> dict[str, Any]:
        """Constructor parameters (configs as dicts), JSON-ready."""
        params = {k: getattr(self, k) for k in self._PARAMS}
        params["feature_config"] = asdict(self._features())
        params["augmentation"] = asdict(self._augmentation())
        return params

    def _features(self) -> FeatureConfig:
        return self.feature_config or FeatureConfig()

    def _augmentation(self) -> AugmentConfig:
        return self.augmentation or AugmentConfig()

    def _network_config(self):
        from autocomplete3d.classify.network import NetworkConfig

        return NetworkConfig(
            in_channels=self._features().n_channels,
            conv_channels=self.conv_channels,
            kernel_size=self.kernel_size,
            hidden_size=self.hidden_size,
            dropout=float(self.dropout),
            n_classes=len(SHAPES),
        )

    def _check_params(self, network: bool = True) -> None:
        def positive_int(name: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")

        for name in ("epochs", "batch_size", "patience", "inference_threads"):
            positive_int(name)
        if self.threads is not None:
            positive_int("threads")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"weight_decay must be >= 0, got {self.weight_decay!r}")
        if not 0.0 < self.val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if network:  # validates the network sizes (imports torch)
            self._network_config()

    # ------------------------------------------------------------------ training
    def fit(
        self,
        X,
        y,
        X_val=None,
        y_val=None,
        *,
        sample_weight=None,
        callback: Callable[[dict], None] | None = None,
    ) -> MotionClassifier:
        """Train on motions ``X`` with labels ``y``; early-stop on ``(X_val, y_val)``.

        Parameters
        ----------
        X : sequence of (m_i, 3) or array (b, m, 3)
            Raw velocity commands, m/s.
        y : sequence
            Labels: :class:`Shape`, shape names or class indices.
        X_val, y_val : optional
            Validation motions (pilots not in ``X``); when omitted ``val_fraction`` of
            ``X`` is split off at random.
        sample_weight : array_like (b,), optional
            Per-motion weights (multiplied by class-balancing weights).
        callback : callable, optional
            Called after each epoch with the epoch's history row.

        Returns
        -------
        MotionClassifier
            self, with ``classes_``, ``temperature_``, ``history_``, ``best_epoch_``,
            ``n_parameters_``.
        """
        import torch

        from autocomplete3d.classify.network import MotionNet, count_parameters

        self._check_params()
        motions = as_motion_list(X)
        labels = encode_labels(y)
        if len(labels) != len(motions):
            raise ValueError(f"X has {len(motions)} motions but y has {len(labels)} labels")
        w = np.ones(len(motions)) if sample_weight is None else np.asarray(sample_weight, float)
        if w.shape != (len(motions),) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"sample_weight must be {len(motions)} finite weights >= 0")
        rng = np.random.default_rng(self.seed)
        if X_val is None:
            if y_val is not None:
                raise ValueError("y_val given without X_val")
            order = rng.permutation(len(motions))
            n_val = max(1, int(round(self.val_fraction * len(motions))))
            if n_val >= len(motions):
                raise ValueError(
                    f"need at least 2 motions to split off validation, got {len(motions)}"
                )
            val_idx, tr_idx = order[:n_val], order[n_val:]
            val_motions = [motions[i] for i in val_idx]
            val_labels = labels[val_idx]
            motions = [motions[i] for i in tr_idx]
            labels, w = labels[tr_idx], w[tr_idx]
        else:
            val_motions = as_motion_list(X_val)
            val_labels = encode_labels(y_val)
            if len(val_labels) != len(val_motions):
                raise ValueError(
                    f"X_val has {len(val_motions)} motions but y_val has {len(val_labels)} labels"
                )
        present = np.bincount(labels, minlength=len(SHAPES))
        balance = np.where(present > 0, len(labels) / (len(SHAPES) * np.maximum(present, 1)), 0.0)
        w = w * balance[labels]
        val_count = np.bincount(val_labels, minlength=len(SHAPES))
        val_balance = np.where(
            val_count > 0, len(val_labels) / (len(SHAPES) * np.maximum(val_count, 1)), 0.0
        )
        val_w = torch.as_tensor(val_balance[val_labels], dtype=torch.float32)

        n_threads = torch.get_num_threads()
        torch.set_num_threads(int(self.threads or n_threads))
        aug_rng, shuffle_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(2)
        )
        fcfg = self._features()
        aug = self._augmentation() if self.augment else None
        if aug is not None:  # long motions: a cheap PAA first (every epoch re-augments them)
            motions = [_shorten(v, 4 * fcfg.length) for v in motions]
        pool = ThreadPoolExecutor(max_workers=1)  # next epoch's inputs while this one trains

        def inputs():
            if aug is None:
                return torch.from_numpy(features(motions, fcfg))
            return torch.from_numpy(features(motions, fcfg, rng=aug_rng, augmentation=aug))

        try:
            torch.manual_seed(self.seed)
            net = MotionNet(self._network_config())
            opt = torch.optim.Adam(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
            sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=0.5, patience=2)
            pending = pool.submit(inputs)
            xv = torch.from_numpy(features(val_motions, fcfg))
            yv = torch.from_numpy(val_labels)
            yt = torch.from_numpy(labels)
            wt = torch.as_tensor(w, dtype=torch.float32)
            loss_fn = torch.nn.CrossEntropyLoss(reduction="none")
            history: list[dict] = []
            best = (math.inf, -1, None)
            epochs = range(1, self.epochs + 1)
            bar = None
            if self.progress:
                from tqdm.auto import tqdm

                bar = tqdm(epochs, desc="training", unit="epoch")
                epochs = bar
            xt = None
            for epoch in epochs:
                if aug is not None or xt is None:
                    xt = pending.result()
                    if aug is not None and epoch < self.epochs:
                        pending = pool.submit(inputs)
                net.train()
                order = torch.from_numpy(shuffle_rng.permutation(len(motions)))
                total, weight_sum, correct, seen = 0.0, 0.0, 0, 0
                for start in range(0, len(order), self.batch_size):
                    idx = order[start : start + self.batch_size]
                    if len(idx) < 2:  # BatchNorm needs two samples
                        continue
                    logits = net(xt[idx])
                    lw = wt[idx]
                    loss = (loss_fn(logits, yt[idx]) * lw).sum() / lw.sum().clamp_min(1e-12)
                    opt.zero_grad()
                    loss.backward()
                    opt.step()
                    total += loss.item() * lw.sum().item()
                    weight_sum += lw.sum().item()
                    correct += int((logits.argmax(1) == yt[idx]).sum())
                    seen += len(idx)
                val_logits = self._eval_logits(net, xv)
                vl = (loss_fn(val_logits, yv) * val_w).sum() / val_w.sum().clamp_min(1e-12)
                row = {
                    "epoch": epoch,
                    "train_loss": total / max(weight_sum, 1e-12),
                    "train_accuracy": correct / max(seen, 1),
                    "val_loss": vl.item(),
                    "val_accuracy": (val_logits.argmax(1) == yv).float().mean().item(),
                    "lr": float(opt.param_groups[0]["lr"]),
                }
                history.append(row)
                sched.step(row["val_loss"])
                if row["val_loss"] < best[0] - 1e-4:
                    best = (row["val_loss"], epoch, copy.deepcopy(net.state_dict()))
                if bar is not None:
                    bar.set_postfix(
                        loss=f"{row['train_loss']:.3f}",
                        val_loss=f"{row['val_loss']:.3f}",
                        val_acc=f"{row['val_accuracy']:.3f}",
                    )
                if callback is not None:
                    callback(row)
                if epoch - best[1] >= self.patience:
                    break
            if bar is not None:
                bar.close()
            net.load_state_dict(best[2])
            net.eval()
            val_logits = self._eval_logits(net, xv).numpy()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            torch.set_num_threads(n_threads)

        self._network = net
        self._session = None
        self._source_dir = None
        self.classes_ = np.asarray(SHAPE_NAMES)
        self.temperature_ = fit_temperature(val_logits, val_labels)
        self.history_ = tuple(history)
        self.best_epoch_ = int(best[1])
        self.n_parameters_ = int(count_parameters(net))
        self.n_train_ = len(motions)
        self.n_val_ = len(val_motions)
        if not hasattr(self, "provenance_"):
            self.provenance_: dict[str, Any] = {}
        return self

    @staticmethod
    def _eval_logits(net, x):
        import torch

        net.eval()
        with torch.no_grad():
            return torch.cat([net(x[i : i + _CHUNK]) for i in range(0, len(x), _CHUNK)])

    # ------------------------------------------------------------------ inference
    def _check_fitted(self) -> None:
        if not hasattr(self, "temperature_"):
            raise ValueError("this MotionClassifier is not fitted: call fit() or load() first")

    @property
    def network_(self):
        """The PyTorch :class:`MotionNet` (loaded from ``model.pt`` on first use)."""
        self._check_fitted()
        if self._network is None:
            import torch

            from autocomplete3d.classify.network import MotionNet

            if self._source_dir is None:
                raise ValueError("no network weights: fit() or load() a model with model.pt")
            net = MotionNet(self._network_config())
            state = torch.load(self._source_dir / "model.pt", map_location="cpu", weights_only=True)
            net.load_state_dict(state)
            self._network = net.eval()
        return self._network

    def _backend(self) -> str:
        if self.backend == "auto":
            return "onnx" if (self._session is not None or _have_onnxruntime()) else "torch"
        return self.backend

    def _get_session(self):
        if self._session is None:
            cfg = self._features()
            self._session = _ort_session(
                export_onnx(self.network_, cfg.length, cfg.n_channels), self.inference_threads
            )
        return self._session

    def transform(self, X) -> np.ndarray:
        """Network inputs ``(b, n, c)`` float32 of motions ``X`` (no augmentation)."""
        return features(X, self._features())

    def logits_from_features(self, x: np.ndarray, backend: str | None = None) -> np.ndarray:
        """Uncalibrated logits ``(b, 3)`` of network inputs ``(b, n, c)``."""
        self._check_fitted()
        backend = backend or self._backend()
        if backend not in ("onnx", "torch"):
            raise ValueError(f"backend must be 'onnx' or 'torch', got {backend!r}")
        x = np.ascontiguousarray(x, dtype=np.float32)
        cfg = self._features()
        if x.ndim != 3 or x.shape[1:] != (cfg.length, cfg.n_channels):
            raise ValueError(f"x must be (b, {cfg.length}, {cfg.n_channels}), got {x.shape}")
        if backend == "onnx":
            sess = self._get_session()
            return np.concatenate(
                [sess.run(None, {"x": x[i : i + _CHUNK]})[0] for i in range(0, len(x), _CHUNK)]
            ).astype(float)
        import torch

        return self._eval_logits(self.network_, torch.from_numpy(x)).numpy().astype(float)

    def predict_proba(self, X, backend: str | None = None) -> np.ndarray:
        """Calibrated class probabilities.

        Parameters
        ----------
        X : (m, 3), (b, m, 3) or sequence of (m_i, 3)
            Raw velocity commands of whole or partial motions, m/s.
        backend : {"onnx", "torch"}, optional
            Override the engine for this call.

        Returns
        -------
        np.ndarray
            ``(b, 3)``, rows sum to 1, columns in :data:`types.SHAPES` order.
        """
        self._check_fitted()
        return softmax(self.logits_from_features(self.transform(X), backend), self.temperature_)

    def predict(self, X, backend: str | None = None) -> np.ndarray:
        """Most probable shape names ``(b,)`` (entries of ``classes_``)."""
        return self.classes_[np.argmax(self.predict_proba(X, backend), axis=1)]

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> Path:
        """Write ``model.json``, ``model.pt`` and ``model.onnx`` into directory ``path``."""
        import torch

        self._check_fitted()
        out = Path(path)
        if out.exists() and not out.is_dir():
            raise ValueError(f"model path {str(out)!r} exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        net = self.network_.eval()
        cfg = self._features()
        onnx_bytes = export_onnx(net, cfg.length, cfg.n_channels)
        torch.save(net.state_dict(), out / "model.pt")
        (out / "model.onnx").write_bytes(onnx_bytes)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "version": __version__,
            "torch_version": torch.__version__,
            "classes": [str(c) for c in self.classes_],
            "params": self.get_params(),
            "network": self._network_config().to_dict(),
            "temperature": self.temperature_,
            "best_epoch": self.best_epoch_,
            "n_parameters": self.n_parameters_,
            "n_train": getattr(self, "n_train_", None),
            "n_val": getattr(self, "n_val_", None),
            "history": list(self.history_),
            "provenance": getattr(self, "provenance_", {}),
        }
        (out / "model.json").write_text(json.dumps(meta, indent=2, default=_json_default) + "\n")
        if getattr(self, "evidence_", None) is not None:
            self.evidence_.save(out)
        return out

    @classmethod
    def load(cls, path: str | Path, backend: str = "auto") -> MotionClassifier:
        """Load a model directory written by :meth:`save`.

        With ONNX Runtime installed (``backend`` "auto" or "onnx") torch is not imported
        until the PyTorch network is asked for.
        """
        src = Path(path)
        meta_path = src / "model.json"
        if not meta_path.is_file():
            raise ValueError(
                f"no model at {str(src)!r}: expected {meta_path.name} in that directory"
            )
        meta = json.loads(meta_path.read_text())
        if meta.get("format") != FORMAT:
            raise ValueError(
                f"{str(meta_path)!r} is not a motion classifier (format {meta.get('format')!r})"
            )
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"model format version {meta.get('format_version')!r} is not supported "
                f"(this version reads {FORMAT_VERSION})"
            )
        if tuple(meta["classes"]) != SHAPE_NAMES:
            raise ValueError(f"model classes {meta['classes']!r} differ from {SHAPE_NAMES!r}")
        params = dict(meta["params"])
        feature_config = FeatureConfig(**params.pop("feature_config"))
        aug = params.pop("augmentation")
        aug = {k: tuple(v) if isinstance(v, list) else v for k, v in aug.items()}
        params["backend"] = backend
        clf = cls(feature_config=feature_config, augmentation=AugmentConfig(**aug), **params)
        clf._check_params(network=False)
        clf.classes_ = np.asarray(meta["classes"])
        clf.temperature_ = float(meta["temperature"])
        clf.history_ = tuple(meta.get("history", ()))
        clf.best_epoch_ = int(meta.get("best_epoch", -1))
        clf.n_parameters_ = int(meta.get("n_parameters", -1))
        clf.provenance_ = dict(meta.get("provenance", {}))
        clf._source_dir = src
        # Whole-motion geometric evidence (:mod:`.evidence`), if it was trained for this model.
        clf.evidence_ = EvidenceCombiner.load(src)
        onnx_path = src / "model.onnx"
        if backend in ("auto", "onnx") and onnx_path.is_file() and _have_onnxruntime():
            clf._session = _ort_session(str(onnx_path), clf.inference_threads)
        elif backend == "onnx":
            raise ValueError(f"backend 'onnx' needs onnxruntime and {str(onnx_path)!r}")
        elif not (src / "model.pt").is_file():
            raise ValueError(f"no weights at {str(src / 'model.pt')!r}")
        return clf


def _shorten(v: np.ndarray, n: int) -> np.ndarray:
    """PAA of ``v`` to ``n`` samples when longer (averaging keeps the noise level honest)."""
    from autocomplete3d.resample import paa

    return paa(v, n) if v.shape[0] > n else v


def _json_default(obj):
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def load_default(backend: str = "auto") -> MotionClassifier:
    """The model shipped in the package (trained by ``autocomplete3d train``)."""
    if not (DEFAULT_MODEL_DIR / "model.json").is_file():
        raise ValueError(
            f"no default model in {str(DEFAULT_MODEL_DIR)!r}: train one with "
            "'autocomplete3d train --data DIR --out MODEL'"
        )
    return MotionClassifier.load(DEFAULT_MODEL_DIR, backend=backend)
