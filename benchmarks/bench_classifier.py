"""Classifier benchmark: latency (PyTorch eager vs ONNX Runtime), accuracy on held-out
pilots, and the "which invariance helps" ablation. Prints side-by-side tables.

    .venv/bin/python benchmarks/bench_classifier.py --data DIR [--model MODEL] [--ablation]

* Latency: one prediction (batch 1, one CPU thread) of a whole motion, features included,
  p50 / p90 over repeated calls; the network alone; the extra cost per file of a 100-file
  batch; and the cold start of loading a model in a fresh process.
* Accuracy: the model on the test pilots of DIR (the split of its own training seed):
  whole motions, and the prefix at the 2nd change point of each detector.
* Ablation (``--ablation``): none / normalise / augment / both, each trained with the same
  reduced settings on the same pilot split, evaluated on the held-out pilots as flown and
  on a seeded "shifted" copy of them (random yaw, speed x0.5-2, sample rate x0.5-2, 10 deg
  axis tilt) standing in for pilots and places unlike the training ones.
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


def accuracy(model_dir: Path, data_dir: Path) -> None:
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.training.prepare import PrefixConfig

    clf = MotionClassifier.load(model_dir)
    seed = int(clf.provenance_.get("settings", {}).get("seed", 0))
    ds, splits, (_, _, ex) = held_out(data_dir, seed, PrefixConfig(n_random=0))
    trained_on = clf.provenance_.get("data", {})
    print(f"\n## Accuracy on held-out pilots of {data_dir} ({len(splits[2])} motions, "
          f"{len({m.pilot_id for m in splits[2]})} pilots, seed {seed}; model trained on "
          f"data seed {trained_on.get('seed')}, {trained_on.get('size')} motions)")  # fmt: skip
    for k, v in accuracy_rows(clf, ex).items():
        print(f"{k:<32}{v:>8.3f}")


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
    p.add_argument("--max-motions", type=int, default=None, help="ablation data subset")
    args = p.parse_args()
    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR
    from autocomplete3d.dataset.io import load_dataset

    model = args.model or DEFAULT_MODEL_DIR
    motions = [np.asarray(m.velocity) for m in load_dataset(args.data).motions[:100]]
    latency(model, motions, args.repeat)
    accuracy(model, args.data)
    if args.ablation:
        ablation(args.data, args.epochs, args.max_motions)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
