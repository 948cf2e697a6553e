"""Train the motion classifier on a dataset and write the model with its report.

``train(data_dir, out_dir, config)``:

1. loads the dataset and splits it by pilot (train / validation / test: no pilot in two);
2. turns each motion into prefix examples (:mod:`.prepare`): at the detected change points
   from the 2nd on, at random orbit angles, and the whole motion;
3. fits :class:`~autocomplete3d.classify.classifier.MotionClassifier` (Adam, cross-entropy,
   early stopping on the validation pilots' loss, temperature scaling);
4. evaluates on the held-out test pilots and writes into ``out_dir``: the model
   (``model.json`` with provenance, ``model.pt``, ``model.onnx``), ``metrics.json``,
   ``learning_curves.png`` and ``confusion_matrix.png``.
"""

from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d import __version__
from autocomplete3d.training.prepare import Examples, PrefixConfig, examples_from_motions
from autocomplete3d.types import SHAPE_NAMES

#: Orbit-angle bins (degrees) of the streaming breakdown.
ORBIT_BINS_DEG: tuple[float, ...] = (0.0, 120.0, 180.0, 240.0, 300.0, 360.0, math.inf)


@dataclass(frozen=True)
class TrainConfig:
    """Settings of one training run (all seeded by ``seed``).

    Parameters
    ----------
    epochs, batch_size, lr, weight_decay, patience
        Optimisation: Adam, at most ``epochs``, early stopping after ``patience`` epochs
        without a lower validation loss.
    seed : int
        Seeds the split, the random prefixes, weights, shuffling, dropout and augmentation.
    augment : bool
        Train-time augmentation (yaw, mirror, tilt, speed, time stretch, wobble, noise).
    lead_in : float
        Probability of a straight lead-in before an example (an approach to the orbit;
        :class:`~autocomplete3d.classify.features.AugmentConfig`); 0: none.
    normalise : bool
        Speed / heading / turning-direction normalisation of the inputs.
    resampling : {"interpolate", "paa"}
        Input resampling (``"paa"`` is the thesis's Algorithm 2).
    channels : {"velocity", "kinematic", "geometric", "axis"}
        Thesis's 3 velocity channels, 5 with horizontal speed and turning rate, 6 with
        the relative horizontal curvature too (the default), 8 with the relative distance
        from a fitted axis and the relative height too.
    length : int
        Network input length.
    smoothing : int
        Moving-average width over the resampled velocities (``FeatureConfig.smoothing``).
    conv_channels, kernel_size, hidden_size, dropout
        Network sizes.
    split : (float, float, float)
        Pilot split fractions (train, validation, test).
    prefixes : PrefixConfig
        Which prefixes of each motion become examples.
    max_motions : int, optional
        Use a seeded random subset of at most this many motions.
    families : tuple of str, optional
        Train on the motions of these operator families only (``dataset generate --family``:
        ``project``, ``human``, ``autopilot``); ``None``: all. Leaving a family out is how a
        model is measured on operators it was not built on.
    threads : int
        torch threads.
    workers : int
        Processes for change-point detection while preparing examples.
    progress : bool
        tqdm progress bars.
    """

    epochs: int = 30
    batch_size: int = 128
    lr: float = 3e-3
    weight_decay: float = 1e-5
    patience: int = 5
    seed: int = 0
    augment: bool = True
    lead_in: float = 0.0
    normalise: bool = True
    resampling: str = "interpolate"
    channels: str = "geometric"
    smoothing: int = 0
    length: int = 200
    conv_channels: int = 32
    kernel_size: int = 5
    hidden_size: int = 48
    dropout: float = 0.2
    split: tuple[float, float, float] = (0.7, 0.15, 0.15)
    prefixes: PrefixConfig = field(default_factory=PrefixConfig)
    max_motions: int | None = None
    families: tuple[str, ...] | None = None
    threads: int = 1
    workers: int = 2
    progress: bool = True

    def __post_init__(self) -> None:

        for name in ("epochs", "batch_size", "patience", "threads", "workers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.max_motions is not None and (
            isinstance(self.max_motions, bool) or self.max_motions < 3
        ):
            raise ValueError(f"max_motions must be None or >= 3, got {self.max_motions!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        split = tuple(float(x) for x in self.split)
        if len(split) != 3 or min(split) <= 0 or abs(sum(split) - 1) > 1e-6:
            raise ValueError(f"split must be 3 positive fractions summing to 1, got {self.split!r}")
        object.__setattr__(self, "split", split)
        if self.families is not None:
            families = tuple(str(f) for f in self.families)
            if not families:
                raise ValueError("families must be None (all) or name at least one family")
            object.__setattr__(self, "families", families)
        if not isinstance(self.prefixes, PrefixConfig):
            raise ValueError(f"prefixes must be a PrefixConfig, got {type(self.prefixes).__name__}")
        self.feature_config()  # validates resampling / channels / length
        from autocomplete3d.classify.features import AugmentConfig

        AugmentConfig(lead_in=self.lead_in)  # validates lead_in

    @classmethod
    def quick(cls, **overrides: Any) -> TrainConfig:
        """A run of well under a minute: a small network, few motions, few epochs."""
        settings: dict[str, Any] = dict(
            epochs=4, patience=4, conv_channels=16, hidden_size=16, max_motions=240,
            prefixes=PrefixConfig(max_changepoints=2, n_random=1),
        )  # fmt: skip
        settings.update(overrides)
        return cls(**settings)

    @classmethod
    def thesis(cls, **overrides: Any) -> TrainConfig:
        """The thesis's configuration (§3.1, §4.1) on this project's training code.

        Algorithm 1 change points (the prefixes it would classify, from the 2nd on) and the
        whole motion; the three raw velocity channels, not normalised; Algorithm 2
        resampling (PAA down, zero padding up); no augmentation. Network and optimiser as
        the default run, so only the input pipeline differs.
        """
        settings: dict[str, Any] = dict(
            augment=False, normalise=False, resampling="paa", channels="velocity",
            prefixes=PrefixConfig(detectors=("thesis",), n_random=0),
        )  # fmt: skip
        settings.update(overrides)
        return cls(**settings)

    def feature_config(self):
        """The :class:`~autocomplete3d.classify.features.FeatureConfig` of this run."""
        from autocomplete3d.classify.features import FeatureConfig

        return FeatureConfig(
            length=self.length,
            resampling=self.resampling,
            normalise=self.normalise,
            channels=self.channels,
            smoothing=self.smoothing,
        )

    def to_dict(self) -> dict:
        """JSON-ready settings."""
        d = asdict(self)
        d["split"] = list(self.split)
        d["prefixes"]["detectors"] = list(self.prefixes.detectors)
        return d


@dataclass(frozen=True, eq=False)
class TrainResult:
    """What :func:`train` produced.

    Attributes
    ----------
    classifier : MotionClassifier
        The fitted classifier (as saved in ``model_dir``).
    metrics : dict
        The content of ``metrics.json``.
    model_dir : Path
        Directory of the model and its report.
    metrics_path, learning_curves_path, confusion_matrix_path : Path
        The report files.
    """

    classifier: Any
    metrics: dict
    model_dir: Path
    metrics_path: Path
    learning_curves_path: Path
    confusion_matrix_path: Path

    @property
    def accuracy(self) -> float:
        """Whole-motion accuracy on the held-out test pilots."""
        return float(self.metrics["accuracy"])


def make_classifier(config: TrainConfig):
    """An unfitted :class:`MotionClassifier` with the settings of ``config``."""
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.classify.features import AugmentConfig

    return MotionClassifier(
        feature_config=config.feature_config(),
        augment=config.augment,
        augmentation=AugmentConfig(lead_in=config.lead_in),
        conv_channels=config.conv_channels,
        kernel_size=config.kernel_size,
        hidden_size=config.hidden_size,
        dropout=config.dropout,
        epochs=config.epochs,
        batch_size=config.batch_size,
        lr=config.lr,
        weight_decay=config.weight_decay,
        patience=config.patience,
        seed=config.seed,
        threads=config.threads,
        progress=config.progress,
    )


def describe_source(motions) -> str:
    """Readable name of where the motions came from ("simulated pilots" for ``sim``)."""
    sources = sorted({m.source for m in motions})
    names = {"sim": "simulated pilots", "ui": "people flying the simulator in the browser UI"}
    return " + ".join(names.get(s, s) for s in sources)


def evaluate(classifier, examples: Examples) -> dict:
    """Metrics of ``classifier`` on ``examples``: whole motions, change-point prefixes
    (the streaming decisions), all prefixes and accuracy per orbit-angle bin."""
    from autocomplete3d.training.report import classification_metrics

    proba = classifier.predict_proba(list(examples.sequences))
    y = examples.labels
    kinds = np.asarray(examples.kinds)
    det = np.asarray(examples.detector)
    out: dict[str, Any] = {}
    whole = kinds == "whole"
    out["whole_motion"] = classification_metrics(y[whole], proba[whole])
    out["all_prefixes"] = classification_metrics(y, proba)
    stream: dict[str, Any] = {}
    for name in sorted({str(d) for d in det[kinds == "changepoint"]}):
        sel = (kinds == "changepoint") & (det == name)
        second = sel & (examples.changepoint_rank == 2)
        m2 = classification_metrics(y[second], proba[second])
        ang = examples.orbit_rad[second]
        ang = ang[np.isfinite(ang)]
        m2["median_orbit_deg"] = float(np.degrees(np.median(ang))) if len(ang) else None
        m2["share_within_200deg"] = float(np.mean(np.degrees(ang) <= 200.0)) if len(ang) else None
        stream[name] = {
            "second_changepoint": m2,
            "all_changepoints": classification_metrics(y[sel], proba[sel]),
        }
    out["changepoint_prefixes"] = stream
    bins = {}
    deg = np.degrees(examples.orbit_rad)
    for lo, hi in zip(ORBIT_BINS_DEG[:-1], ORBIT_BINS_DEG[1:], strict=True):
        sel = ~whole & (deg >= lo) & (deg < hi)
        if sel.any():
            key = f"{lo:.0f}-{hi:.0f}deg" if math.isfinite(hi) else f">={lo:.0f}deg"
            bins[key] = {
                "n": int(sel.sum()),
                "accuracy": float(np.mean(proba[sel].argmax(1) == y[sel])),
            }
    out["prefix_accuracy_by_orbit_angle"] = bins
    return out


def _subsample(motions, max_motions: int | None, seed: int):
    if max_motions is None or len(motions) <= max_motions:
        return tuple(motions)
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.choice(len(motions), size=max_motions, replace=False))
    return tuple(motions[i] for i in keep)


def train(
    data_dir: str | Path, out_dir: str | Path, config: TrainConfig | None = None
) -> TrainResult:
    """Train, evaluate on held-out pilots, and write the model and its report.

    Parameters
    ----------
    data_dir : path
        Dataset directory (:func:`autocomplete3d.dataset.io.load_dataset`).
    out_dir : path
        Model directory to write (created).
    config : TrainConfig, optional
        Settings (defaults when omitted).

    Returns
    -------
    TrainResult
    """
    from autocomplete3d.dataset.io import load_dataset, split_by_pilot
    from autocomplete3d.training.report import plot_confusion, plot_learning_curves

    cfg = config or TrainConfig()
    started = time.perf_counter()
    ds = load_dataset(data_dir)
    if len(ds) == 0:
        raise ValueError(f"dataset {str(data_dir)!r} holds no motions")
    motions = ds.motions
    if cfg.families is not None:
        from autocomplete3d.dataset.generate import motion_family

        motions = [m for m in motions if motion_family(m) in cfg.families]
        if not motions:
            raise ValueError(f"dataset {str(data_dir)!r} holds no motions of the families "
                             f"{', '.join(cfg.families)}")
    motions = _subsample(motions, cfg.max_motions, cfg.seed)
    splits = split_by_pilot(motions, fractions=cfg.split, seed=cfg.seed)
    for name, part in zip(("train", "validation", "test"), splits, strict=True):
        if not part:
            raise ValueError(f"the {name} split is empty: the dataset needs more pilots")
    say = print if cfg.progress else (lambda *a, **k: None)
    say(
        f"{len(motions)} motions of {len(ds.pilot_ids)} pilots: "
        f"{', '.join(f'{len(p)} {n}' for p, n in zip(splits, ('train', 'val', 'test'), strict=True))}"
        "; preparing prefixes (change-point detection)..."
    )
    examples = [
        examples_from_motions(part, cfg.prefixes, seed=cfg.seed + k, workers=cfg.workers)
        for k, part in enumerate(splits)
    ]
    ex_train, ex_val, ex_test = examples
    say(f"examples: {len(ex_train)} train, {len(ex_val)} val, {len(ex_test)} test")
    clf = make_classifier(cfg).fit(
        list(ex_train.sequences),
        ex_train.labels,
        list(ex_val.sequences),
        ex_val.labels,
        sample_weight=ex_train.motion_weights(),
    )
    test_metrics = evaluate(clf, ex_test)
    fit_seconds = time.perf_counter() - started
    whole = test_metrics["whole_motion"]
    manifest = ds.manifest
    data = {
        "dir": str(Path(data_dir)),
        "source": describe_source(motions),
        "seed": manifest.get("seed"),
        "size": len(ds),
        "used": len(motions),
        "schema_version": manifest.get("schema_version"),
        "generator": manifest.get("generator"),
        "created_by_command": manifest.get("created_by_command"),
        "split": {
            name: {
                "pilots": sorted({m.pilot_id for m in part}),
                "motions": len(part),
                "examples": len(ex),
            }
            for name, part, ex in zip(
                ("train", "validation", "test"), splits, examples, strict=True
            )
        },
    }
    metrics = {
        "evaluated_on": (
            f"held-out test pilots ({len(data['split']['test']['pilots'])} pilots, "
            f"{len(splits[2])} motions of {data['source']}), not seen in training or validation"
        ),
        "accuracy": whole["accuracy"],
        "macro_f1": whole["macro_f1"],
        "per_class": whole["per_class"],
        "ece": whole["ece"],
        "confusion": whole["confusion"],
        **test_metrics,
        "validation_whole_motion": evaluate(clf, ex_val)["whole_motion"],
        "data": data,
        "training": {
            "config": cfg.to_dict(),
            "epochs_run": len(clf.history_),
            "best_epoch": clf.best_epoch_,
            "temperature": clf.temperature_,
            "n_parameters": clf.n_parameters_,
            "seconds": round(fit_seconds, 1),
            "machine": f"{platform.machine()} {platform.system()}, torch threads {cfg.threads}",
        },
        "classes": list(SHAPE_NAMES),
        "version": __version__,
    }
    clf.provenance_ = {
        "trained_by": "autocomplete3d train",
        "version": __version__,
        "data": {k: v for k, v in data.items() if k != "split"}
        | {"test_pilots": data["split"]["test"]["pilots"]},
        "settings": cfg.to_dict(),
        "metrics": {
            "evaluated_on": metrics["evaluated_on"],
            "whole_motion_accuracy": whole["accuracy"],
            "whole_motion_macro_f1": whole["macro_f1"],
            "whole_motion_ece": whole["ece"],
            "all_prefixes_accuracy": test_metrics["all_prefixes"]["accuracy"],
            "second_changepoint_accuracy": {
                k: v["second_changepoint"].get("accuracy")
                for k, v in test_metrics["changepoint_prefixes"].items()
            },
        },
    }
    out = clf.save(out_dir)
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2) + "\n")
    curves = plot_learning_curves(clf.history_, clf.best_epoch_, out / "learning_curves.png")
    panels = [("whole motions, test pilots", np.asarray(whole["confusion"]))]
    for name, v in test_metrics["changepoint_prefixes"].items():
        if v["second_changepoint"].get("n"):
            panels.append(
                (
                    f"at 2nd change point ({name}), test pilots",
                    np.asarray(v["second_changepoint"]["confusion"]),
                )
            )
    confusion = plot_confusion(panels, out / "confusion_matrix.png")
    say(
        f"test pilots: whole-motion accuracy {whole['accuracy']:.3f}, macro F1 "
        f"{whole['macro_f1']:.3f}, ECE {whole['ece']:.3f}; all prefixes "
        f"{test_metrics['all_prefixes']['accuracy']:.3f}; model in {out}"
    )
    return TrainResult(
        classifier=clf,
        metrics=metrics,
        model_dir=out,
        metrics_path=metrics_path,
        learning_curves_path=curves,
        confusion_matrix_path=confusion,
    )


def ablation_configs(base: TrainConfig) -> dict[str, TrainConfig]:
    """The four variants of the "which invariance helps" ablation."""
    return {
        "none": replace(base, augment=False, normalise=False),
        "normalise": replace(base, augment=False, normalise=True),
        "augment": replace(base, augment=True, normalise=False),
        "both": replace(base, augment=True, normalise=True),
    }
