"""The shipped recogniser on held-out logs changed the ways another pilot or logger might change them.

    .venv/bin/python benchmarks/bench_robustness.py --data DIR [--model MODEL] [--seed 0]
        [--no-whole]

The steady pilots' motions of the held-out test pilots of ``DIR`` (``autocomplete3d dataset
generate``; split by pilot as the shipped model's training was: seed 0, 70 / 15 / 15 %) are
classified as they are and after each change below, side by side in one run:

* resampled to 50 Hz and to 8 Hz (linear interpolation);
* flown 2.5 times faster and 0.4 times as fast (velocities scaled, time compressed);
* 5 s of hover (sticks near rest, 0.01 m/s noise) before the motion, or after it;
* 4 s of straight flight along the first command before the motion (an approach);
* 0.1 m/s Gaussian noise on every command;
* turned 90 degrees about the vertical; the clock started at 1e6 s.

Columns: the streaming recogniser's share of logs committed and the accuracy of its labels
(as ``predict``); whole-motion accuracy of the network alone and with the geometric evidence
(as ``predict --whole``; ``--no-whole`` skips that column, which costs three fits a log).
All figures are from simulated pilots.
"""

from __future__ import annotations

import argparse

import numpy as np


def _resample(t, v, hz):
    tn = np.arange(t[0], t[-1], 1.0 / hz)
    return tn, np.column_stack([np.interp(tn, t, v[:, k]) for k in range(3)])


def _pad(t, v, seconds, where, kind, rng):
    dt = float(np.median(np.diff(t)))
    k = int(seconds / dt)
    if kind == "hover":
        extra = rng.normal(0.0, 0.01, (k, 3))
    else:
        extra = np.tile(v[0] if where == "start" else v[-1], (k, 1))
    if where == "start":
        return np.concatenate([t[0] - dt * np.arange(k, 0, -1), t]), np.vstack([extra, v])
    return np.concatenate([t, t[-1] + dt * np.arange(1, k + 1)]), np.vstack([v, extra])


def _yaw(v, a):
    c, s = np.cos(a), np.sin(a)
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])


def variants(rng: np.random.Generator) -> dict:
    """Name -> ``f(t, v) -> (t, v)``, each change of a log (seeded by ``rng``)."""
    return {
        "as generated": lambda t, v: (t, v),
        "50 Hz": lambda t, v: _resample(t, v, 50.0),
        "8 Hz": lambda t, v: _resample(t, v, 8.0),
        "speed x2.5": lambda t, v: (t / 2.5, v * 2.5),
        "speed x0.4": lambda t, v: (t / 0.4, v * 0.4),
        "hover 5 s first": lambda t, v: _pad(t, v, 5.0, "start", "hover", rng),
        "hover 5 s last": lambda t, v: _pad(t, v, 5.0, "end", "hover", rng),
        "straight 4 s first": lambda t, v: _pad(t, v, 4.0, "start", "straight", rng),
        "noise 0.1 m/s": lambda t, v: (t, v + rng.normal(0.0, 0.1, v.shape)),
        "yaw 90 deg": lambda t, v: (t, _yaw(v, np.pi / 2)),
        "clock at 1e6 s": lambda t, v: (t + 1e6, v),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="dataset directory")
    ap.add_argument("--model", default=None, help="model directory (default: the shipped one)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the noise and hovers")
    ap.add_argument("--no-whole", action="store_true", help="skip the evidence column")
    args = ap.parse_args()

    from tqdm import tqdm

    from autocomplete3d.classify.classifier import MotionClassifier, load_default
    from autocomplete3d.dataset.io import load_dataset
    from autocomplete3d.recognise import classify_whole, recognise_many
    from autocomplete3d.training.evidence import held_out_motions
    from autocomplete3d.types import SHAPES

    clf = MotionClassifier.load(args.model) if args.model else load_default()
    test = held_out_motions(load_dataset(args.data).motions, "steady")
    y = np.array([SHAPES.index(m.shape) for m in test])
    rows = []
    for name, change in tqdm(variants(np.random.default_rng(args.seed)).items(), desc="variants"):
        streams = [change(np.asarray(m.t, float), np.asarray(m.velocity, float)) for m in test]
        res = recognise_many(streams, clf)
        lab = np.array([-1 if r.label is None else SHAPES.index(r.label) for r in res])
        com = lab >= 0
        net = np.argmax(clf.predict_proba([v for _, v in streams]), axis=1)
        whole = (np.nan if args.no_whole else
                 np.mean([np.argmax(classify_whole(v, clf, t=t)) for t, v in streams] == y))
        rows.append((name, com.mean(), np.mean(lab[com] == y[com]) if com.any() else np.nan,
                     np.mean(net == y), whole))
    print(f"\n## {len(test)} steady held-out motions of {args.data} (simulated pilots)\n")
    print(f"{'log':<22}{'committed':>10}{'right':>8}{'whole, network':>16}"
          f"{'whole + evidence':>18}")
    base = rows[0]
    for name, c, r, n, w in rows:
        print(f"{name:<22}{c:>10.2f}{r:>8.3f}{n:>16.3f}{w:>18.3f}"
              + ("" if name == base[0] else f"   ({c - base[1]:+.2f} / {r - base[2]:+.3f})"))
    print("\n(in brackets: committed / right against the logs as generated; the network "
          "column classifies the whole log as given, the evidence column as predict --whole)")


if __name__ == "__main__":
    main()
