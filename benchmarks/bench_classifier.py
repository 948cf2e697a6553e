"""Classifier benchmark: latency (PyTorch eager vs ONNX Runtime), accuracy side by side on
held-out pilots, the streaming threshold trade-off, and the "which invariance helps" ablation.

    pip install -e '.[bench]'   # aeon for the MiniRocket column (optional)
    python benchmarks/bench_classifier.py --data DIR [--model MODEL] [--cache DIR]
        [--candidates DIR] [--no-minirocket] [--ablation]

All figures are from simulated pilots (the dataset DIR, split by pilot with the shipped
model's training seed, so its test pilots were seen by none of the models).

* Latency: one prediction (batch 1, one CPU thread) of a whole motion, features included,
  p50 / p90 over repeated calls; the network alone; the extra cost per file of a 100-file
  batch; and the cold start of loading a model in a fresh process.
* Side by side, in one run, on the same held-out motions: the shipped model; the thesis
  configuration (Algorithm 1 prefixes, raw velocity channels, PAA / zero padding, no
  augmentation, same network and training code: ``TrainConfig.thesis()``, trained once and
  cached in ``--cache``); a MiniRocket baseline (aeon: MiniRocket transform + ridge CV on
  the normalised resampled velocities, fitted on the same training pilots, cached too); and
  every model directory under ``--candidates`` (``python -m
  autocomplete3d.training.candidates``). Rows: whole-motion accuracy, accuracy at the 2nd
  change point of each detector (median orbit angle there in the label), per-class F1,
  predict p50 at batch 1.
* Streaming: the held-out flights fed sample by sample through ``Recogniser.step`` at
  threshold 1 (it never commits, so every decision is recorded) and replayed for lower
  thresholds (:func:`autocomplete3d.recognise.first_commit`): accuracy of the committed
  labels, share of flights committed, median orbit angle at the commit.
* Ablation (``--ablation``): none / normalise / augment / both, each trained with the same
  reduced settings on the same pilot split, evaluated on the held-out pilots as flown and
  on a seeded "shifted" copy of them (random yaw, speed x0.5-2, sample rate x0.5-2, 10 deg
  axis tilt) standing in for pilots and places unlike the training ones.

Timings taken while the machine is busy are inflated: compare the columns of one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np


def _percentiles(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 90))


def _time(fn, repeat: int) -> list[float]:
    for _ in range(min(10, repeat)):
        fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def latency(model_dir: Path, motions: list[np.ndarray], repeat: int) -> None:
    import torch

    from autocomplete3d.classify.classifier import MotionClassifier

    torch.set_num_threads(1)
    clf = MotionClassifier.load(model_dir)
    v = motions[0]
    x = clf.transform([v])
    rows = []
    batch = motions[:100]
    for backend in ("torch", "onnx"):
        net = _percentiles(_time(lambda b=backend: clf.logits_from_features(x, b), repeat))
        full = _percentiles(_time(lambda b=backend: clf.predict_proba([v], b), repeat))
        t1 = np.median(_time(lambda b=backend: clf.predict_proba(batch[:1], b), 20))
        t100 = np.median(_time(lambda b=backend: clf.predict_proba(batch, b), 5))
        per_file = (t100 - t1) / (len(batch) - 1) * 1e3
        rows.append((backend, net, full, per_file))
    feats = _percentiles(_time(lambda: clf.transform([v]), repeat))
    lt = clf.logits_from_features(clf.transform(motions[:50]), "torch")
    lo = clf.logits_from_features(clf.transform(motions[:50]), "onnx")
    print(f"\n## Latency: batch 1, one CPU thread, {len(v)}-sample motion ({repeat} calls)")
    print(f"features alone (NumPy): p50 {feats[0]:.3f} ms, p90 {feats[1]:.3f} ms")
    print(f"{'engine':<14}{'network p50':>13}{'p90':>8}{'predict p50':>13}{'p90':>8}"
          f"{'per extra file (100)':>22}")  # fmt: skip
    names = {"torch": "PyTorch eager", "onnx": "ONNX Runtime"}
    for backend, net, full, per_file in rows:
        print(f"{names[backend]:<14}{net[0]:>10.3f} ms{net[1]:>8.3f}{full[0]:>10.3f} ms"
              f"{full[1]:>8.3f}{per_file:>19.3f} ms")  # fmt: skip
    print(f"ONNX vs PyTorch logits, 50 motions: max |diff| = {np.abs(lt - lo).max():.2e}")
    code = (
        "import time, sys; t = time.perf_counter()\n"
        "from autocomplete3d.classify.classifier import MotionClassifier\n"
        f"c = MotionClassifier.load({str(model_dir)!r}, backend=sys.argv[1])\n"
        "import numpy as np; c.predict_proba([np.ones((300, 3))])\n"
        "print(time.perf_counter() - t, 'torch' in sys.modules)\n"
    )
    for backend in ("onnx", "torch"):
        out = subprocess.run(
            [sys.executable, "-c", code, backend], capture_output=True, text=True, check=True
        ).stdout.split()
        print(f"cold start, fresh process, import + load + first prediction ({backend}): "
              f"{float(out[0]) * 1e3:.0f} ms (torch imported: {out[1]})")  # fmt: skip
    size = sum(p.stat().st_size for p in model_dir.iterdir() if p.name.startswith("model."))
    print(f"model files: {size / 1024:.0f} KiB, {clf.n_parameters_} parameters")


def shifted(motions, seed: int):
    """Seeded copies under conditions unlike training: yaw, speed, sample rate, tilt."""
    from autocomplete3d.classify.features import AugmentConfig, augment

    cfg = AugmentConfig(
        yaw=True, mirror=False, tilt_max_rad=np.radians(10.0), speed_scale=(0.5, 2.0),
        time_stretch=(0.5, 2.0), speed_wobble=0.0, noise=0.0,
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    return [augment(v, rng, cfg) for v in motions]


def accuracy_rows(clf, ex) -> dict:
    """Whole-motion and 2nd-change-point accuracies, as flown and shifted."""
    kinds = np.asarray(ex.kinds)
    out = {}
    groups = {"whole": kinds == "whole"}
    for det in sorted({d for d in ex.detector if d}):
        groups[f"2nd cp ({det})"] = (
            (kinds == "changepoint") & (np.asarray(ex.detector) == det) & (ex.changepoint_rank == 2)
        )
    for name, sel in groups.items():
        seqs = [s for s, k in zip(ex.sequences, sel, strict=True) if k]
        y = ex.labels[sel]
        if not len(y):
            continue
        out[name] = float(np.mean(clf.predict_proba(seqs).argmax(1) == y))
        out[name + ", shifted"] = float(np.mean(clf.predict_proba(shifted(seqs, 7)).argmax(1) == y))
    return out


def held_out(data_dir: Path, seed: int, prefixes, max_motions: int | None = None):
    from autocomplete3d.dataset.io import load_dataset, split_by_pilot
    from autocomplete3d.training.prepare import examples_from_motions
    from autocomplete3d.training.train import _subsample

    ds = load_dataset(data_dir)
    splits = split_by_pilot(_subsample(ds.motions, max_motions, seed), seed=seed)
    return (
        ds,
        splits,
        [
            examples_from_motions(p, prefixes, seed=seed + k, workers=2)
            for k, p in enumerate(splits)
        ],
    )


def load_columns(model_dir: Path, cache: Path, candidates: Path | None, data_dir: Path):
    """The probabilistic models compared: shipped, thesis configuration, candidates."""
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.training.train import TrainConfig, train

    cols = {"shipped": MotionClassifier.load(model_dir)}
    thesis_dir = cache / "thesis"
    if not (thesis_dir / "model.json").is_file():
        print(f"training the thesis configuration into {thesis_dir} (cached for reruns)...",
              flush=True)  # fmt: skip
        train(data_dir, thesis_dir, TrainConfig.thesis(progress=False))
    thesis = MotionClassifier.load(thesis_dir)
    trained_on = thesis.provenance_.get("data", {}).get("dir")
    if trained_on is not None and Path(trained_on).resolve() != data_dir.resolve():
        raise SystemExit(f"error: {thesis_dir} holds a thesis-configuration model trained on "
                         f"{trained_on}, not {data_dir}: give another --cache")  # fmt: skip
    cols["thesis config"] = thesis
    if candidates is not None:
        for d in sorted(p for p in candidates.iterdir() if (p / "model.json").is_file()):
            if d.resolve() != thesis_dir.resolve():
                cols[d.name] = MotionClassifier.load(d)
    return cols


class MiniRocketBaseline:
    """MiniRocket transform + ridge classifier CV (aeon) on the normalised, resampled
    velocities; fitted on the training pilots' whole motions and change-point prefixes."""

    def __init__(self, seed: int = 0, max_train: int = 4000) -> None:
        from autocomplete3d.classify.features import FeatureConfig

        self.config = FeatureConfig(channels="velocity")
        self.seed = seed
        self.max_train = max_train

    def _x(self, seqs):
        from autocomplete3d.classify.features import features

        return np.ascontiguousarray(features(seqs, self.config).transpose(0, 2, 1), np.float64)

    def fit(self, ex):
        from aeon.classification.convolution_based import MiniRocketClassifier

        rng = np.random.default_rng(self.seed)
        idx = np.arange(len(ex))
        if len(idx) > self.max_train:
            idx = np.sort(rng.choice(idx, self.max_train, replace=False))
        self.model_ = MiniRocketClassifier(random_state=self.seed, n_jobs=1)
        self.model_.fit(self._x([ex.sequences[i] for i in idx]), ex.labels[idx])
        self.n_train_ = len(idx)
        return self

    def predict_proba(self, seqs):
        """One-hot of the ridge classifier's decision (it has no probabilities)."""
        pred = np.concatenate(
            [self.model_.predict(self._x(seqs[i : i + 512])) for i in range(0, len(seqs), 512)]
        ).astype(int)
        return np.eye(3)[pred]


def minirocket(cache: Path, tr, seed: int, data_dir: Path):
    """The fitted MiniRocket baseline, from ``cache`` or fitted and cached; None without aeon."""
    import pickle

    try:
        import aeon  # noqa: F401
    except ImportError:
        print("MiniRocket baseline skipped: aeon is not installed (pip install -e '.[bench]')")
        return None
    import hashlib

    key = hashlib.sha256(" ".join([str(data_dir.resolve()), *tr.motion_ids]).encode()).hexdigest()
    path = cache / f"minirocket-seed{seed}-{key[:12]}.pkl"
    if path.is_file():
        return pickle.loads(path.read_bytes())
    t0 = time.perf_counter()
    print("fitting MiniRocket (numba compiles on first use)...", flush=True)
    model = MiniRocketBaseline(seed).fit(tr)
    print(f"  {model.n_train_} training examples, {time.perf_counter() - t0:.0f} s", flush=True)
    cache.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(model))
    return model


def latency_p50(models: dict, v: np.ndarray, repeat: int) -> dict[str, float]:
    """Median ms of one prediction (batch 1) per model, timed round robin (one call of each
    model in turn) so that a change in the machine's load hits every column alike."""
    times: dict[str, list[float]] = {name: [] for name in models}
    for k in range(repeat + 10):
        for name, clf in models.items():
            t0 = time.perf_counter()
            clf.predict_proba([v])
            if k >= 10:  # warm-up calls
                times[name].append(time.perf_counter() - t0)
    return {name: float(np.median(t) * 1e3) for name, t in times.items()}


def _orbit_deg(m, index: int) -> float:
    return float(np.degrees(abs(m.orbit_angle[min(index, len(m.orbit_angle) - 1)])))


def stream_decisions(clf, motions, detector: str = "turn"):
    """Every decision of a recogniser that never commits, streamed sample by sample."""
    from autocomplete3d.recognise import Recogniser, RecogniserConfig, run

    rec = Recogniser(clf, RecogniserConfig(detector=detector, threshold=1.0))
    return [run(rec, m.t, m.velocity).recognitions for m in motions]


def tradeoff(decisions, motions, thresholds) -> dict[float, tuple[float, float, float]]:
    """Per threshold: accuracy of committed labels, share committed, median commit angle."""
    from autocomplete3d.recognise import first_commit
    from autocomplete3d.types import SHAPES, parse_shape

    out = {}
    for thr in thresholds:
        right, angles = [], []
        for recs, m in zip(decisions, motions, strict=True):
            c = first_commit(recs, thr)
            if c is not None:
                right.append(int(np.argmax(c.probabilities)) == SHAPES.index(parse_shape(m.shape)))
                angles.append(_orbit_deg(m, c.index))
        n = len(right)
        out[thr] = (
            float(np.mean(right)) if n else float("nan"),
            n / len(motions),
            float(np.median(angles)) if n else float("nan"),
        )
    return out


THRESHOLDS = (0.6, 0.7, 0.8, 0.9, 0.95, 0.98)


def evidence_rows(cols: dict, test, table: dict) -> None:
    """Whole-motion accuracy with geometric evidence (``predict --whole``) and its CPU time
    per motion, for the columns whose model has a combiner (``nan`` for the others)."""
    from autocomplete3d.recognise import classify_whole
    from autocomplete3d.types import SHAPES

    for name, clf in cols.items():
        acc = ms = float("nan")
        if getattr(clf, "evidence_", None) is not None:
            t0 = time.thread_time()
            hits = [int(classify_whole(m.velocity, clf, t=m.t).argmax()) == SHAPES.index(m.shape)
                    for m in test]
            ms = 1e3 * (time.thread_time() - t0) / len(test)
            acc = float(np.mean(hits))
        table[name]["accuracy, whole + geometric evidence"] = acc
        table[name]["whole + evidence, CPU ms per motion"] = ms


def compare(model_dir: Path, data_dir: Path, cache: Path, candidates: Path | None,
            repeat: int, use_minirocket: bool, max_motions: int | None = None) -> None:  # fmt: skip
    """Side by side on the same held-out pilots: accuracy, F1, decision angle, latency."""
    import torch

    from autocomplete3d.training.prepare import PrefixConfig
    from autocomplete3d.training.report import classification_metrics
    from autocomplete3d.types import SHAPE_NAMES

    torch.set_num_threads(1)
    cols = load_columns(model_dir, cache, candidates, data_dir)
    seed = int(cols["shipped"].provenance_.get("settings", {}).get("seed", 0))
    ds, splits, (tr, _, ex) = held_out(data_dir, seed, PrefixConfig(n_random=0), max_motions)
    if use_minirocket:
        mr = minirocket(cache, tr, seed, data_dir)
        if mr is not None:
            cols["MiniRocket"] = mr
    test = splits[2]
    kinds, det = np.asarray(ex.kinds), np.asarray(ex.detector)
    groups = {"whole motion": kinds == "whole"}
    for d in ("turn", "thesis"):
        sel = (kinds == "changepoint") & (det == d) & (ex.changepoint_rank == 2)
        ang = ex.orbit_rad[sel]
        groups[f"2nd cp, {d} ({np.degrees(np.median(ang)):.0f} deg)"] = sel
    table: dict[str, dict[str, float]] = {}
    for name, clf in cols.items():
        t0 = time.perf_counter()
        proba = clf.predict_proba(list(ex.sequences))
        row = {}
        for g, sel in groups.items():
            row[f"accuracy, {g}"] = float(np.mean(proba[sel].argmax(1) == ex.labels[sel]))
        whole = classification_metrics(ex.labels[groups["whole motion"]],
                                       proba[groups["whole motion"]])  # fmt: skip
        for c in SHAPE_NAMES:
            row[f"F1 {c}, whole motion"] = whole["per_class"][c]["f1"]
        table[name] = row
        print(f"  {name}: evaluated in {time.perf_counter() - t0:.0f} s", flush=True)
    for name, ms in latency_p50(cols, np.asarray(test[0].velocity), repeat).items():
        table[name]["predict p50, batch 1, ms"] = ms
    evidence_rows(cols, test, table)
    print(f"\n## Side by side on held-out pilots of {data_dir} ({len(test)} motions of "
          f"{len({m.pilot_id for m in test})} simulated pilots, split seed {seed})")  # fmt: skip
    names = list(table)
    w = max(14, *(len(n) + 2 for n in names))
    print(f"{'':<38}" + "".join(f"{n:>{w}}" for n in names))
    for key in table[names[0]]:
        print(f"{key:<38}" + "".join(f"{table[n][key]:>{w}.3f}" for n in names))
    print("thesis config: Algorithm 1 prefixes + whole motions, raw velocities, PAA / zero "
          "padding, no augmentation, same network and training code; MiniRocket: aeon, 9996 "
          "features, ridge CV, normalised velocities, no probabilities (not streamed)")

    # Streaming: every decision of a never-committing recogniser replays each threshold.
    rows = {}
    for name, clf in cols.items():
        if name == "MiniRocket":
            continue
        t0 = time.perf_counter()
        rows[name] = tradeoff(stream_decisions(clf, test), test, THRESHOLDS)
        print(f"  {name}: streamed in {time.perf_counter() - t0:.0f} s", flush=True)
    print(f"\n## Streaming, turn-angle detector: held-out flights through Recogniser.step "
          f"({len(test)} motions); committed-label accuracy / share committed / median "
          f"orbit angle at the commit (deg)")  # fmt: skip
    print(f"{'threshold':<12}" + "".join(f"{n:>{w + 12}}" for n in rows))
    for thr in THRESHOLDS:
        cells = "".join(
            f"{'{:.3f} / {:.2f} / {:4.0f}'.format(*rows[n][thr]):>{w + 12}}" for n in rows
        )
        print(f"{thr:<12}" + cells)
    print(json.dumps({"table": table, "streaming": {n: {str(k): v for k, v in r.items()}
                                                    for n, r in rows.items()}}))  # fmt: skip


def ablation(data_dir: Path, epochs: int, max_motions: int | None) -> None:
    from autocomplete3d.training.prepare import PrefixConfig
    from autocomplete3d.training.train import TrainConfig, ablation_configs, make_classifier

    base = TrainConfig(epochs=epochs, patience=4, progress=False, max_motions=max_motions)
    ds, splits, (tr, va, te) = held_out(data_dir, base.seed, PrefixConfig(), max_motions)
    print(f"\n## Ablation: {len(splits[0])} train / {len(splits[1])} val / {len(splits[2])} "
          f"test motions (test pilots held out), up to {epochs} epochs each")  # fmt: skip
    table = {}
    for name, cfg in ablation_configs(base).items():
        t0 = time.perf_counter()
        clf = make_classifier(replace(cfg, progress=False)).fit(
            list(tr.sequences), tr.labels, list(va.sequences), va.labels,
            sample_weight=tr.motion_weights(),
        )  # fmt: skip
        table[name] = accuracy_rows(clf, te)
        print(f"  {name}: {time.perf_counter() - t0:.0f} s, {len(clf.history_)} epochs",
              flush=True)  # fmt: skip
    cols = list(table)
    print(f"{'accuracy':<32}" + "".join(f"{c:>11}" for c in cols))
    for row in table[cols[0]]:
        print(f"{row:<32}" + "".join(f"{table[c].get(row, float('nan')):>11.3f}" for c in cols))
    print(json.dumps(table))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, required=True, help="dataset directory")
    p.add_argument("--model", type=Path, default=None, help="model dir (default: shipped)")
    p.add_argument("--repeat", type=int, default=300)
    p.add_argument("--ablation", action="store_true")
    p.add_argument("--epochs", type=int, default=12, help="ablation epochs")
    p.add_argument("--max-motions", type=int, default=None, help="data subset (smoke runs)")
    p.add_argument("--cache", type=Path, default=Path("out/bench_classifier"),
                   help="where the thesis-configuration model and MiniRocket are cached")
    p.add_argument("--candidates", type=Path, default=None,
                   help="directory of more models (one per subdirectory) to compare")
    p.add_argument("--no-minirocket", action="store_true")
    p.add_argument("--no-latency", action="store_true", help="skip the engine latency table")
    args = p.parse_args()
    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR
    from autocomplete3d.dataset.io import load_dataset

    model = args.model or DEFAULT_MODEL_DIR
    motions = [np.asarray(m.velocity) for m in load_dataset(args.data).motions[:100]]
    if not args.no_latency:
        latency(model, motions, args.repeat)
    compare(model, args.data, args.cache, args.candidates, args.repeat, not args.no_minirocket,
            args.max_motions)  # fmt: skip
    if args.ablation:
        ablation(args.data, args.epochs, args.max_motions)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
