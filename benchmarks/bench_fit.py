"""Fit + completion: error and time of our fitter against the thesis's plain method, one run.

Flights are simulated pilots (``autocomplete3d.sim``) flying random primitives (tilt up to
0.2 rad), cut after 200-300 degrees of true orbit travel. The completion error is the
symmetric mean nearest distance between the completion (one revolution) and the pilot's
intended orbit over the next revolution from the cut, divided by that orbit's mean radius.
The thesis baseline's completion is its fitted curve continued for one revolution (eq.
parameters ``t`` from the end of the data, no blending). Times are fit + completion on one
core (BLAS pinned to one thread), p50 over flights.

    .venv/bin/python benchmarks/bench_fit.py [--n 12] [--seed 0]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # "one core": set before numpy loads
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from autocomplete3d.complete import complete_motion, completion_error  # noqa: E402
from autocomplete3d.geometry.fit import fit_helix_thesis  # noqa: E402
from autocomplete3d.geometry.helices import random_helix, sample_by_arc_length  # noqa: E402
from autocomplete3d.sim.orbits import random_task  # noqa: E402
from autocomplete3d.sim.pilots import PilotParams  # noqa: E402
from autocomplete3d.sim.runner import fly  # noqa: E402
from autocomplete3d.sim.world import random_primitive  # noqa: E402
from autocomplete3d.types import SHAPES, Shape  # noqa: E402

METHODS = {
    "ours lm (default)": dict(),
    "ours lm linear": dict(loss="linear"),
}


def make_cases(n_per_class: int, seed: int):
    """Cut flights: (shape, t, positions, intended (m, 3), radius_m, skill)."""
    rng = np.random.default_rng(seed)
    cases = []
    for shape in SHAPES:
        made = 0
        while made < n_per_class:
            prim = random_primitive(rng, shape, [0.0, 0.0, 0.0], max_tilt_rad=0.2)
            task = random_task(rng, prim, revolutions=2.0)
            pilot = PilotParams.random(rng)
            f = fly(task, pilot, seed=int(rng.integers(2**31)))
            cut = math.radians(rng.uniform(200.0, 300.0))
            i = int(np.searchsorted(f.orbit_angle, cut))
            if i >= len(f.t) - 1 or i < 20:
                continue
            phi0 = float(f.orbit_angle[i])
            intended = task.intended_path(np.linspace(phi0, phi0 + 2 * math.pi, 3000))
            loc = prim.pose.local_from_world(intended)
            radius = float(np.mean(np.hypot(loc[:, 0], loc[:, 1])))
            cases.append((shape, f.t[: i + 1], f.position[: i + 1], intended, radius,
                          str(pilot.skill)))
            made += 1
    return cases


def run_ours(case, **kw):
    shape, t, x, intended, radius, _ = case
    t0 = time.perf_counter()
    c = complete_motion(t, x, shape, **kw)
    dt = time.perf_counter() - t0
    return completion_error(c.positions, intended, radius), dt, c.fit.reliable


def run_thesis(case):
    shape, t, x, intended, radius, _ = case
    t0 = time.perf_counter()
    fit = fit_helix_thesis(t, x, shape)
    comp = sample_by_arc_length(fit.params, 0.0, 2 * math.pi, 0.1)
    dt = time.perf_counter() - t0
    return completion_error(comp, intended, radius), dt, fit.reliable


def table(rows: dict[str, list[tuple[Shape, float, float, bool]]]) -> None:
    head = f"{'method':<24}" + "".join(f"{s.value + ' p50/p90':>20}" for s in SHAPES)
    head += f"{'all p50/p90':>16}{'time p50 ms':>13}{'reliable':>10}"
    print(head)
    for name, r in rows.items():
        line = f"{name:<24}"
        for s in SHAPES:
            e = [v[1] for v in r if v[0] is s]
            line += f"{np.median(e):>12.3f}/{np.percentile(e, 90):<7.3f}"
        e = [v[1] for v in r]
        line += f"{np.median(e):>8.3f}/{np.percentile(e, 90):<7.3f}"
        line += f"{1e3 * np.median([v[2] for v in r]):>13.1f}"
        line += f"{np.mean([v[3] for v in r]):>10.2f}"
        print(line)


def timing_synthetic(seed: int) -> None:
    """p50 fit + completion time on noisy synthetic helices of 300 and 1000 points, ours and
    the thesis's method on the same helices, interleaved so machine load hits both alike."""
    print("\nSynthetic helices (noise 5 cm, 250 deg): fit + completion, ms p50 over 10, ours/thesis")
    print(f"{'n':>6}" + "".join(f"{s.value:>16}" for s in SHAPES))
    for n in (300, 1000):
        line = f"{n:>6}"
        rng = np.random.default_rng(seed)
        for shape in SHAPES:
            ours, thesis = [], []
            for _ in range(10):
                p = random_helix(rng, shape, t_ref_s=0.0)
                t = np.linspace(-math.radians(250) / p.angular_rate_radps, 0.0, n)
                x = p.positions_at(t) + rng.normal(scale=0.05, size=(n, 3))
                t0 = time.perf_counter()
                complete_motion(t, x, shape)
                ours.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                fit = fit_helix_thesis(t, x, shape)
                sample_by_arc_length(fit.params, 0.0, 2 * math.pi, 0.1)
                thesis.append(time.perf_counter() - t0)
            line += f"{1e3 * np.median(ours):>9.1f}/{1e3 * np.median(thesis):<6.1f}"
        print(line)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=12, help="flights per class")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ablation", action="store_true", help="also run without each new step")
    args = ap.parse_args()
    t0 = time.perf_counter()
    cases = make_cases(args.n, args.seed)
    print(f"{len(cases)} simulated flights (seed {args.seed}), cut after 200-300 deg; "
          f"flown in {time.perf_counter() - t0:.0f} s\n")
    print("Completion error (fraction of the orbit radius) and fit+completion time")
    rows: dict[str, list] = {}
    for name, kw in METHODS.items():
        rows[name] = [(c[0], *run_ours(c, **kw)) for c in cases]
    rows["thesis (LM, PCA, t=angle)"] = [(c[0], *run_thesis(c)) for c in cases]
    table(rows)
    print("\nReliability flag (default method): share and completion error p50/p90")
    r = rows["ours lm (default)"]
    for flag in (True, False):
        e = [v[1] for v in r if v[3] is flag]
        if e:
            print(f"  reliable={flag!s:<5} {len(e):>3} flights  p50 {np.median(e):.3f}  "
                  f"p90 {np.percentile(e, 90):.3f}")

    cones = [c for c in cases if c[0] is Shape.CONE]
    print("\nCone radius model on the cone flights (ours, default solver): completion error")
    for model in ("linear", "exponential"):
        e = [run_ours(c, cone_model=model)[0] for c in cones]
        print(f"  {model:<12} p50 {np.median(e):.3f}  p90 {np.percentile(e, 90):.3f}  "
              f"mean {np.mean(e):.3f}")
    if args.ablation:
        print("\nAblation (default solver, all flights): completion error p50/p90")
        import autocomplete3d.complete as comp_mod
        from autocomplete3d.geometry import fit as fit_mod

        orig = fit_mod.fit_helix
        for name, kw in {"no re-timing": dict(retime=0), "no evidence test": dict(evidence=0.0),
                         "no cone up prior": dict(up=None)}.items():
            comp_mod.fit_helix = lambda *a, _kw=kw, **k: orig(*a, **{**k, **_kw})
            e = [run_ours(c)[0] for c in cases]
            comp_mod.fit_helix = orig
            print(f"  {name:<18} p50 {np.median(e):.3f}  p90 {np.percentile(e, 90):.3f}")
    timing_synthetic(args.seed)


if __name__ == "__main__":
    main()
