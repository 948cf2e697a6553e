"""Train the geometric-evidence combiner of a model on pilots its network never saw.

    python -m autocomplete3d.training.evidence --data DIR --model MODEL [--seed 0]

splits ``DIR`` by pilot as :func:`~autocomplete3d.training.train.train` did (the same seed and
fractions; the test pilots must match the model's provenance), fits
:class:`~autocomplete3d.classify.evidence.EvidenceCombiner` on the validation pilots' whole
motions, evaluates network alone and combined on the test pilots (by pilot style), prints
the table and writes ``MODEL/evidence.json`` with those metrics and its provenance.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from autocomplete3d.classify.evidence import EVIDENCE_FILE, fit_combiner, geometric_features
from autocomplete3d.types import SHAPES


def pilot_style(motion) -> str:
    """``"intermittent"`` or ``"steady"``: the style of the simulated pilot who flew ``motion``
    (from its truth; ``"steady"`` without one)."""
    pilot = motion.truth.get("pilot", {}) if isinstance(motion.truth, dict) else {}
    return "intermittent" if float(pilot.get("intermittent_s", 0.0) or 0.0) > 0 else "steady"


def held_out_motions(motions, style: str | None = None, seed: int = 0,
                     fractions: tuple[float, float, float] = (0.7, 0.15, 0.15)) -> list:
    """The motions of the test pilots of a split by pilot as :func:`train_evidence` (and the
    shipped model's training) makes it, of pilots of ``style`` only if given."""
    from autocomplete3d.dataset.io import split_by_pilot

    _, _, test = split_by_pilot(motions, fractions=fractions, seed=seed)
    return [m for m in test if style is None or pilot_style(m) == style]


def _table(motions, classifier, desc: str, progress: bool):
    probs, feats, labels, styles = [], [], [], []
    for m in tqdm(motions, desc=desc, unit="motion", disable=not progress):
        probs.append(classifier.predict_proba([m.velocity])[0])
        feats.append(geometric_features(m.t, m.velocity))
        labels.append(SHAPES.index(m.shape))
        styles.append(pilot_style(m))
    return np.array(probs), np.array(feats), np.array(labels), np.array(styles)


def train_evidence(data_dir: str | Path, model_dir: str | Path, seed: int = 0,
                   fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
                   progress: bool = True, families: tuple[str, ...] | None = None) -> dict:
    """Fit, evaluate and save the combiner of ``model_dir``; returns its metrics.

    ``families``: the operator families the model was trained on
    (:attr:`TrainConfig.families`; ``None``: all), so that the split is the model's."""
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.dataset.io import load_dataset, split_by_pilot

    clf = MotionClassifier.load(model_dir)
    ds = load_dataset(data_dir)
    motions = ds.motions
    if families is not None:
        from autocomplete3d.dataset.generate import motion_family

        motions = [m for m in motions if motion_family(m) in families]
    _, val, test = split_by_pilot(motions, fractions=fractions, seed=seed)
    known = clf.provenance_.get("data", {}).get("test_pilots")
    got = sorted({m.pilot_id for m in test})
    if known is not None and sorted(known) != got:
        raise ValueError("this split's test pilots are not the model's: pass the dataset and "
                         "seed the model was trained with (a combiner fitted on the network's "
                         "training pilots would trust it too much)")
    pv, fv, yv, _ = _table(val, clf, "validation pilots", progress)
    pt, ft, yt, st = _table(test, clf, "test pilots", progress)
    comb = fit_combiner(pv, fv, yv)
    pc = comb.probabilities(pt, ft)
    metrics: dict = {"evaluated_on": f"whole motions of {len(got)} held-out test pilots "
                                     f"({len(test)} motions of simulated pilots)"}
    for style in ["all", *sorted(set(st))]:
        k = np.ones(len(st), bool) if style == "all" else st == style
        metrics[style] = {"n": int(k.sum()),
                          "network_accuracy": float(np.mean(pt[k].argmax(1) == yt[k])),
                          "combined_accuracy": float(np.mean(pc[k].argmax(1) == yt[k]))}
    provenance = {"trained_by": "python -m autocomplete3d.training.evidence",
                  "data": {"dir": str(data_dir), "source": "simulated pilots",
                           "seed": ds.manifest.get("seed"), "size": len(ds),
                           "created_by_command": ds.manifest.get("created_by_command")},
                  "fitted_on": f"whole motions of the {len({m.pilot_id for m in val})} "
                               f"validation pilots ({len(val)} motions)",
                  "metrics": metrics}
    replace(comb, provenance=provenance).save(model_dir)
    return metrics


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="dataset directory the model was trained on")
    ap.add_argument("--model", required=True, help="model directory (evidence.json goes there)")
    ap.add_argument("--seed", type=int, default=0, help="the split seed of the model's training")
    ap.add_argument("--families", nargs="+", default=None, metavar="FAMILY",
                    help="the operator families the model was trained on (default: all)")
    args = ap.parse_args(argv)
    try:
        metrics = train_evidence(args.data, args.model, seed=args.seed,
                                 families=None if args.families is None else tuple(args.families))
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"{'pilots':14s} {'n':>5s} {'network':>9s} {'combined':>9s}")
    for style, m in metrics.items():
        if isinstance(m, dict):
            print(f"{style:14s} {m['n']:5d} {m['network_accuracy']:9.3f} {m['combined_accuracy']:9.3f}")
    print(f"wrote {Path(args.model) / EVIDENCE_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
