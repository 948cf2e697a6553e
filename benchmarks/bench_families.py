"""The shipped recogniser on flights of each operator family, with and without approaches.

    .venv/bin/python benchmarks/bench_families.py DIR [DIR ...] [--model MODEL] [--no-whole]

Each ``DIR`` is a dataset from ``autocomplete3d dataset generate --family F --approach-share
A`` (e.g. ``--n 90 --seed 11`` of ``project``, ``human``, ``autopilot``, each with ``A`` 0 and
1). Every motion's velocity log is classified as ``predict --json`` does it (the streaming
recogniser, ``recognise_many``) and as ``predict --json --whole`` does it
(``classify_whole`` with the sample times). Columns:

* streaming ``right`` / ``wrong`` / ``abstain``: shares of motions committed to the true
  label, to another, or to none;
* ``early``: share committed before the orbit began (a decision taken on the approach);
* ``median angle``: median angle travelled round the object from the orbit's start
  (``orbit_start_index`` of the truth) to the committing sample, degrees, over committed
  motions (negative: decided on the approach);
* ``whole``: ``--whole`` accuracy.

Two more tables split the motions by operator (the project's steady and intermittent
pilots, continuous and intermittent humans, PX4-like and ArduPilot-like autopilots) and the
motions with an approach by its kind. All figures are from simulated operators (``autocomplete3d.sim.operators`` and the project's pilots).
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np


def _operator_kind(truth: dict) -> str:
    """Family and style of the operator that flew a motion, from its truth."""
    op = truth.get("operator") or {"family": "project", **truth.get("pilot", {})}
    fam = op.get("family", "project")
    if fam == "human":
        return f"human {op.get('strategy')}"
    if fam == "autopilot":
        return f"autopilot {op.get('style')}"
    return "project " + ("intermittent" if float(op.get("intermittent_s", 0) or 0) > 0
                         else "steady")


def _score(rows) -> tuple:
    lab = np.array([r["label"] for r in rows])
    y = np.array([r["y"] for r in rows])
    com = lab >= 0
    right = float(np.mean(com & (lab == y)))
    wrong = float(np.mean(com & (lab != y)))
    early = float(np.mean([r["early"] for r in rows]))
    ang = [r["angle_deg"] for r in rows if r["label"] >= 0]
    med = float(np.median(ang)) if ang else float("nan")
    whole = [r["whole"] == r["y"] for r in rows if r["whole"] is not None]
    return (len(rows), right, wrong, 1.0 - right - wrong, early, med,
            float(np.mean(whole)) if whole else float("nan"))


def _print(title: str, table: dict) -> None:
    print(f"\n## {title}\n")
    print(f"| {'flights':<28} | n | right | wrong | abstain | early | median angle | whole |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in table.items():
        n, r, w, a, e, m, wh = _score(rows)
        print(f"| {name:<28} | {n} | {r:.2f} | {w:.2f} | {a:.2f} | {e:.2f} | {m:.0f}° | "
              f"{wh:.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", nargs="+", help="dataset directories")
    ap.add_argument("--model", default=None, help="model directory (default: the shipped one)")
    ap.add_argument("--no-whole", action="store_true", help="skip predict --whole")
    args = ap.parse_args()

    from tqdm import tqdm

    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.dataset.generate import motion_family, orbit_span
    from autocomplete3d.dataset.io import load_dataset
    from autocomplete3d.recognise import (
        RecogniserConfig,
        classify_whole,
        default_classifier,
        recognise_many,
    )
    from autocomplete3d.types import SHAPES

    clf = MotionClassifier.load(args.model) if args.model else default_classifier()
    config = RecogniserConfig()
    by_set: dict[str, list] = {}
    by_kind: dict[str, list] = defaultdict(list)
    by_operator: dict[str, list] = defaultdict(list)
    for d in args.data:
        ds = load_dataset(d)
        share = float(ds.manifest.get("config", {}).get("approach_share", 0.0))
        fams = sorted({motion_family(m) for m in ds})
        name = f"{'+'.join(fams)}, approach {share:g}"
        streams = [(np.asarray(m.t, float), np.asarray(m.velocity, float)) for m in ds]
        results = recognise_many(streams, clf, config)
        rows = []
        for m, (t, v), res in tqdm(list(zip(ds, streams, results, strict=True)), desc=name):
            start, _ = orbit_span(m)
            label = -1 if res.label is None else SHAPES.index(res.label)
            angle = early = float("nan")
            if res.decided_at is not None and m.orbit_angle is not None:
                k = int(res.decided_at)
                angle = float(np.degrees(m.orbit_angle[k] - m.orbit_angle[start]))
            early = res.decided_at is not None and int(res.decided_at) < start
            whole = None if args.no_whole else int(np.argmax(
                classify_whole(v, clf, t=t, config=config)))
            row = {"label": label, "y": SHAPES.index(m.shape), "angle_deg": angle,
                   "early": early, "whole": whole}
            rows.append(row)
            approach = "with approach" if start > 0 else "on the orbit"
            by_operator[f"{_operator_kind(m.truth)}, {approach}"].append(row)
            kind = m.truth.get("approach", {}).get("kind", "none")
            if kind != "none":
                by_kind[kind].append(row)
        by_set[f"{name} ({d.rstrip('/').split('/')[-1]})"] = rows
    _print("The shipped model by family and approach (predict --json; whole: --whole)", by_set)
    _print("By operator", dict(sorted(by_operator.items())))
    if by_kind:
        _print("Flights with an approach, by its kind (all families above)", dict(by_kind))


if __name__ == "__main__":
    main()
