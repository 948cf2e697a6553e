"""Which whole cone motions are called cylinders: the cone's taper signal over the pilot's wander.

    .venv/bin/python benchmarks/cone_taper_signal.py --data DIR [DIR ...] [--model MODEL]

For the held-out test pilots of each dataset ``DIR`` (``autocomplete3d dataset generate``;
split by pilot as the shipped model's training was: seed 0, 70 / 15 / 15 %), every cone
motion flown by a steady pilot is classified whole, as ``predict --whole`` does (network and
geometric evidence, :func:`recognise.classify_whole`). Beside each label:

* the taper signal: the rms distance (m) of the best cylindrical helix
  (:func:`geometry.fit.fit_helix`, any axis, position and pitch) from the cone's own
  noise-free intended orbit over the revolutions flown, the most a path can show of the
  cone's radius change;
* the pilot's wander: the median distance (m) of the flown path from that intended orbit
  (the orbit only: not an approach flown before it).

:func:`taper_signal` computes both for one motion (``bench_cross_family.py`` uses it too).

Printed: cone recall by bin of signal over wander, with the share of tilted cones (axis more
than 1 degree off the vertical) in each bin. All figures are from simulated pilots.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

BINS = (0.0, 0.25, 0.5, 1.0, 2.0, math.inf)


def taper_signal(motion) -> tuple[float, float]:
    """``(signal_m, wander_m)`` of a simulated cone motion (see the module docstring), over
    its orbit (:func:`dataset.generate.orbit_span`: an approach flown before it is not the
    pilot's wander about it). A cone whose signal is below its wander cannot be told from
    a cylinder by its path."""
    from scipy.spatial import cKDTree

    from autocomplete3d.dataset.generate import orbit_span
    from autocomplete3d.geometry.fit import fit_helix
    from autocomplete3d.types import Shape

    start, end = orbit_span(motion)
    task = motion.task()
    intended = task.intended_path(np.linspace(0.0, task.total_angle_rad, 800))
    t = np.linspace(0.0, float(motion.t[end] - motion.t[start]), len(intended))
    signal = fit_helix(t, intended, Shape.CYLINDER, evidence=0.0).rmse
    flown = np.asarray(motion.position)[start:end + 1]
    wander = float(np.median(cKDTree(intended).query(flown)[0]))
    return float(signal), wander


def _rows(data: str, clf, progress: bool) -> list[tuple[float, bool, bool]]:
    from tqdm import tqdm

    from autocomplete3d.dataset.io import load_dataset
    from autocomplete3d.recognise import classify_whole
    from autocomplete3d.training.evidence import held_out_motions
    from autocomplete3d.types import SHAPES, Shape

    steady = held_out_motions(load_dataset(data).motions, "steady")
    cones = [m for m in steady if m.shape == Shape.CONE]
    out = []
    for m in tqdm(cones, desc=f"cones of {data}", unit="motion", disable=not progress):
        signal, wander = taper_signal(m)
        probs = classify_whole(m.velocity, clf, t=m.t)
        tilted = float(np.array(m.truth["pose"]["rotation"])[2][2]) < math.cos(math.radians(1.0))
        out.append((signal / max(wander, 1e-9), SHAPES[int(np.argmax(probs))] == Shape.CONE,
                    tilted))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", nargs="+", required=True, help="dataset directories")
    ap.add_argument("--model", default=None, help="model directory (default: the shipped one)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args()

    from autocomplete3d.classify.classifier import MotionClassifier, load_default

    clf = MotionClassifier.load(args.model) if args.model else load_default()
    print("## Whole cone motions of steady simulated pilots (held-out test pilots), "
          "classified as `predict --whole` does")
    for data in args.data:
        r = np.array(_rows(data, clf, not args.no_progress), dtype=float).reshape(-1, 3)
        print(f"\n{data}: {len(r)} cone motions, recall {r[:, 1].mean():.3f}\n")
        print(f"{'taper signal / wander':<24}{'motions':>8}{'cone recall':>13}{'tilted':>9}")
        for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
            k = (r[:, 0] >= lo) & (r[:, 0] < hi)
            name = f"{lo:g}-{hi:g}" if math.isfinite(hi) else f">= {lo:g}"
            rec = f"{r[k, 1].mean():.2f}" if k.any() else "-"
            til = f"{r[k, 2].mean():.2f}" if k.any() else "-"
            print(f"{name:<24}{int(k.sum()):>8}{rec:>13}{til:>9}")
    print("\n(taper signal: rms of the best cylinder about the cone's noise-free orbit; "
          "wander: median distance of the flown path from that orbit)")


if __name__ == "__main__":
    main()
