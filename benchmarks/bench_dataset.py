"""Dataset generation rate and the simulated manual condition against the thesis.

Part 1 flies one thesis-sized orbit per skill and shape (a cylinder of radius 2.5 m, a cone of
base radius 3 m, a 4 x 4 m box, height 5-6 m, standoff 2 m, climbing 2 m per revolution) and
prints the time and distance flown, to compare with the thesis's manual condition (Table 4.2:
36.6-39.1 s and 27.5-30.6 m per trial), plus the RMS standoff error.

Part 2 generates ``--n`` motions with ``--workers`` processes and prints motions per second,
simulated seconds per CPU second, and the mean length of a motion.

Usage::

    .venv/bin/python benchmarks/bench_dataset.py --n 40 --workers 1
    .venv/bin/python benchmarks/bench_dataset.py --n 80 --workers 2 --balance thesis
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from autocomplete3d.dataset.generate import generate_dataset
from autocomplete3d.dataset.io import load_dataset
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import SKILLS, PilotParams
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.world import Box, Cone, Cylinder


def manual_condition(seeds: int) -> None:
    shapes = {
        "cylinder": Cylinder(2.5, 6.0),
        "cone": Cone(3.0, 6.0),
        "box": Box(4.0, 4.0, 5.0),
    }
    print(f"Manual orbits of thesis-sized shapes ({seeds} seeds each; mean +- std)")
    print(f"{'skill':13s} {'shape':9s} {'time s':>12s} {'distance m':>12s} {'standoff rms m':>15s}")
    for skill in SKILLS:
        for name, prim in shapes.items():
            task = OrbitTask(prim, 1, 1, 2.0, 0.0, 1.0, 2.0)
            t, d, e = [], [], []
            for s in range(seeds):
                f = fly(task, PilotParams.preset(skill), seed=s)
                t.append(f.duration_s)
                d.append(f.path_length_m)
                e.append(float(np.sqrt(np.mean((f.standoff() - 2.0) ** 2))))
            print(f"{skill.value:13s} {name:9s} {np.mean(t):6.1f} +- {np.std(t):3.1f} "
                  f"{np.mean(d):6.1f} +- {np.std(d):3.1f} {np.mean(e):15.2f}")
    print("thesis Table 4.2 manual: cylinder 39.1 s 29.6 m; cone 36.6 s 30.6 m; "
          "box 36.7 s 27.5 m\n")


def generation(n: int, workers: int, balance: str, seed: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ds"
        wall0, cpu0 = time.perf_counter(), time.process_time()
        generate_dataset(n, seed=seed, out=out, balance=balance, workers=workers,
                         progress=False)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        ds = load_dataset(out)
        sim_s = sum(float(m.t[-1] - m.t[0]) for m in ds)
        samples = sum(len(m) for m in ds)
        print(f"{'n':>5s} {'workers':>7s} {'wall s':>8s} {'motions/s':>10s} "
              f"{'sim s / wall s':>15s} {'mean motion s':>14s} {'samples':>8s} {'redrawn':>8s}")
        red = sum(ds.manifest["redrawn"].values())
        print(f"{n:5d} {workers:7d} {wall:8.1f} {n / wall:10.2f} {sim_s / wall:15.1f} "
              f"{sim_s / n:14.1f} {samples:8d} {red:8d}")
        if workers == 1:
            print(f"(main-process CPU {cpu:.1f} s)")
        print("class counts:", ds.class_counts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--balance", choices=["balanced", "thesis"], default="balanced")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=3, help="seeds per skill and shape in part 1")
    args = ap.parse_args()
    manual_condition(args.seeds)
    generation(args.n, args.workers, args.balance, args.seed)


if __name__ == "__main__":
    main()
