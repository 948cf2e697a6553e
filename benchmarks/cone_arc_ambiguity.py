"""How far a cone orbit can be told from a cylinder orbit by its path alone, by arc flown.

    .venv/bin/python benchmarks/cone_arc_ambiguity.py [--n 200] [--seed 0]

For ``--n`` seeded cone tasks drawn as the dataset generator draws them
(:func:`sim.world.random_primitive`, :func:`sim.orbits.random_task`, tilted in the same
share), the *intended* orbit itself (noise-free: what a perfect pilot would fly) is cut after
an arc of 180-360 degrees and fitted with the cylindrical helix (:func:`geometry.fit.fit_helix`,
any axis, position and pitch). The rms distance of that fit from the cone's path is the
largest difference the path can show between the two shapes; the pilots' standoff wander
(``PilotParams.standoff_error_m`` of the simulated cohort, :func:`dataset.generate.make_cohort`)
is the noise that hides it. Printed per arc: the median and 90th percentile of the cylinder
fit's rms over the cone's path, the radius change along the arc, and the share of tasks where
the fit's rms exceeds the median pilot's wander.

All figures are from simulated tasks and pilots.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="cone tasks")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    from tqdm import tqdm

    from autocomplete3d.dataset.generate import GenerationConfig, make_cohort
    from autocomplete3d.geometry.fit import fit_helix
    from autocomplete3d.sim.orbits import random_task
    from autocomplete3d.sim.world import random_primitive
    from autocomplete3d.types import Shape

    cfg = GenerationConfig()
    wander = np.array([p.standoff_error_m for p in make_cohort(240, args.seed)])
    arcs = (180, 200, 240, 270, 360)
    rms = {a: [] for a in arcs}
    drop = {a: [] for a in arcs}
    rng = np.random.default_rng(args.seed)
    for _ in tqdm(range(args.n), desc="cone tasks", unit="task"):
        tilt = cfg.max_tilt_rad if rng.uniform() < cfg.tilted_fraction else 0.0
        prim = random_primitive(rng, Shape.CONE, np.zeros(3), max_tilt_rad=tilt)
        task = random_task(rng, prim, revolutions=1.0)
        phi0 = task.start_angle_rad
        for a in arcs:
            phi = np.linspace(phi0, phi0 + math.radians(a), 400)
            path = task.intended_path(phi)
            step = np.linalg.norm(np.diff(path, axis=0), axis=1)
            t = np.concatenate(([0.0], np.cumsum(step))) / 1.0  # flown at 1 m/s
            fit = fit_helix(t, path, Shape.CYLINDER)
            rms[a].append(fit.rmse)
            radial = np.linalg.norm(prim.pose.local_from_world(path)[:, :2], axis=1)
            drop[a].append(abs(radial[-1] - radial[0]))
    med_w = float(np.median(wander))
    print(f"\n## A cylinder fitted to the noise-free path of a cone orbit ({args.n} simulated "
          f"cone tasks, seed {args.seed})")  # fmt: skip
    print(f"pilots' standoff wander (cohort of 240): median {med_w * 100:.1f} cm, "
          f"10-90 % {np.percentile(wander, 10) * 100:.1f}-{np.percentile(wander, 90) * 100:.1f} cm")  # fmt: skip
    print(f"\n{'arc':>5}{'radius change':>16}{'cylinder fit rms':>18}{'p90':>8}"
          f"{'rms > median wander':>22}")  # fmt: skip
    for a in arcs:
        r = np.asarray(rms[a]) * 100
        print(f"{a:>4}°{np.median(drop[a]) * 100:>13.1f} cm{np.median(r):>15.1f} cm"
              f"{np.percentile(r, 90):>5.1f} cm{np.mean(r > med_w * 100):>20.0%}")  # fmt: skip


if __name__ == "__main__":
    main()
