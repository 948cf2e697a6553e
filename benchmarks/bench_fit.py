"""Fit + completion: error and time of our fitter against the thesis's plain method, one run.

Flights are simulated pilots (``autocomplete3d.sim``) flying random primitives (tilt up to
0.2 rad), cut after 200-300 degrees of true orbit travel. The completion error is the
symmetric mean nearest distance between the completion (one revolution) and the pilot's
intended orbit over the next revolution from the cut, divided by that orbit's mean radius.
The thesis baseline's completion is its fitted curve continued for one revolution (eq.
parameters ``t`` from the end of the data, no blending). Times are fit + completion on one
core (BLAS pinned to one thread), p50 over flights, as the thread's CPU time
(``time.thread_time``): on a shared machine wall time also counts the time other processes
hold the core, CPU time does not (it still suffers their cache and memory traffic).

    .venv/bin/python benchmarks/bench_fit.py [--n 12] [--seed 0 | --seeds 0,1,2] [--ablation]

The ``reliable`` thresholds were calibrated on ``--n 30 --seed 0``; other seeds are held out.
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
from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD, fit_helix_thesis  # noqa: E402
from autocomplete3d.geometry.helices import random_helix, sample_by_arc_length  # noqa: E402
from autocomplete3d.geometry.reliability import ReliabilityConfig  # noqa: E402
from autocomplete3d.sim.orbits import random_task  # noqa: E402
from autocomplete3d.sim.pilots import PilotParams  # noqa: E402
from autocomplete3d.sim.runner import fly  # noqa: E402
from autocomplete3d.sim.world import random_primitive  # noqa: E402
from autocomplete3d.types import SHAPES, Shape  # noqa: E402

METHODS = {
    "ours lm (default)": dict(),
    "ours lm linear": dict(loss="linear"),
    "ours no tilt prior": dict(fit_options=dict(tilt_prior_rad=None)),
    "ours, held cone slope 0": dict(fit_options=dict(cone_slope_prior=0.0)),
    "ours, cone slope kept >2se": dict(fit_options=dict(cone_slope_evidence=2.0)),
    "ours, old FD box jac": dict(box_jac="fd"),
    # The same fits judged by the wander gate too (errors as the default's; reliable differs).
    "ours, wander gate": dict(fit_options=dict(config=ReliabilityConfig(wander_gate=True,
                                                                        orbit_rev=2.0))),
    "ours, climb prior 0.6": dict(fit_options=dict(climb_prior_m_per_rad=0.6)),
}
#: Completion error above which a completion is called bad in the reliability table.
BAD_ERROR = 0.25


def _box_jac_finite_difference(shape, cone_model, d, sx, phase, omega, tau, parts=None):
    """The box Jacobian as it was before the analytic one: forward differences of the
    rounded rectangle by phase, half sizes and corner fraction (other kinds unchanged)."""
    from autocomplete3d.geometry import fit as fit_mod

    if shape is not Shape.BOX:
        return _ANALYTIC_JAC(shape, cone_model, d, sx, phase, omega, tau, parts)
    s = omega * tau
    out = np.zeros((len(s), 3, 2 + len(sx)))
    loc = fit_mod._local(shape, cone_model, d, sx, phase, s)
    h = 1e-6
    out[:, :, 0] = (fit_mod._local(shape, cone_model, d, sx, phase + h, s) - loc) / h
    out[:, :2, 1] = d * out[:, :2, 0] * tau[:, None]
    out[:, 2, 1] = sx[3] * tau
    for j, step in ((0, 1e-6 * (1 + abs(sx[0]))), (1, 1e-6 * (1 + abs(sx[1]))), (2, 1e-6)):
        e = np.array(sx, dtype=float)
        e[j] += step
        out[:, :2, 2 + j] = (fit_mod._local(shape, cone_model, d, e, phase, s)[:, :2] - loc[:, :2]) / step
    out[:, 2, 5] = s
    return loc, out


def _box_u_table(a, b, rc, angle):
    """The polar angle -> perimeter parameter map as it was: a 721-point table."""
    from autocomplete3d.geometry.helices import TWO_PI, rounded_rectangle

    u = np.linspace(0.0, TWO_PI, 721)
    xy = rounded_rectangle(a, b, rc, u)
    pol = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    return np.interp(np.mod(angle, TWO_PI), pol, u)


def _set_box_jacobian(kind: str) -> None:
    """Switch the fitter's box Jacobian: ``"analytic"`` (ours) or ``"fd"`` (the old way)."""
    from autocomplete3d.geometry import init as init_mod
    from autocomplete3d.geometry import model as model_mod

    fd = kind == "fd"
    model_mod.local_jacobian = _box_jac_finite_difference if fd else _ANALYTIC_JAC
    model_mod.box_u_from_angle = _box_u_table if fd else _ANALYTIC_U
    init_mod.box_u_from_angle = _box_u_table if fd else _ANALYTIC_U


from autocomplete3d.geometry import fit as _fit_mod  # noqa: E402

_ANALYTIC_JAC = _fit_mod._local_jac
_ANALYTIC_U = _fit_mod.box_u_from_angle


def make_cases(n_per_class: int, seed: int, style: str = "steady"):
    """Cut flights: (shape, t, positions, intended (m, 3), radius_m, skill, object axis (3,));
    pilots of ``style`` (``PilotParams.random``)."""
    rng = np.random.default_rng(seed)
    cases = []
    for shape in SHAPES:
        made = 0
        while made < n_per_class:
            prim = random_primitive(rng, shape, [0.0, 0.0, 0.0], max_tilt_rad=0.2)
            task = random_task(rng, prim, revolutions=2.0)
            pilot = PilotParams.random(rng, style=style)
            f = fly(task, pilot, seed=int(rng.integers(2**31)))
            cut = math.radians(rng.uniform(200.0, 300.0))
            i = int(np.searchsorted(f.orbit_angle, cut))
            if i >= len(f.t) - 1 or i < 20:
                continue
            phi0 = float(f.orbit_angle[i])
            intended = task.intended_path(np.linspace(phi0, phi0 + 2 * math.pi, 3000))
            radius = task.mean_axis_distance_m(intended)
            cases.append((shape, f.t[: i + 1], f.position[: i + 1], intended, radius,
                          str(pilot.skill), prim.pose.rotation[:, 2].copy()))
            made += 1
    return cases


def run_ours(case, box_jac: str = "analytic", **kw):
    shape, t, x, intended, radius = case[:5]
    _set_box_jacobian(box_jac)
    t0 = time.thread_time()
    c = complete_motion(t, x, shape, **kw)
    dt = time.thread_time() - t0
    _set_box_jacobian("analytic")
    return completion_error(c.positions, intended, radius), dt, c.fit.reliable


def run_thesis(case):
    shape, t, x, intended, radius = case[:5]
    t0 = time.thread_time()
    fit = fit_helix_thesis(t, x, shape)
    comp = sample_by_arc_length(fit.params, 0.0, 2 * math.pi, 0.1)
    dt = time.thread_time() - t0
    return completion_error(comp, intended, radius), dt, fit.reliable


def table(rows: dict[str, list[tuple[Shape, float, float, bool]]]) -> None:
    head = f"{'method':<24}" + "".join(f"{s.value + ' p50/p90':>20}" for s in SHAPES)
    head += f"{'all p50/p90':>16}{'time p50 ms':>13}{'box ms':>8}{'reliable':>10}"
    print(head)
    for name, r in rows.items():
        line = f"{name:<24}"
        for s in SHAPES:
            e = [v[1] for v in r if v[0] is s]
            line += f"{np.median(e):>12.3f}/{np.percentile(e, 90):<7.3f}"
        e = [v[1] for v in r]
        line += f"{np.median(e):>8.3f}/{np.percentile(e, 90):<7.3f}"
        line += f"{1e3 * np.median([v[2] for v in r]):>13.1f}"
        line += f"{1e3 * np.median([v[2] for v in r if v[0] is Shape.BOX]):>8.1f}"
        line += f"{np.mean([v[3] for v in r]):>10.2f}"
        print(line)


def pooled_intervals(r: list[tuple[Shape, float, float, bool]]) -> None:
    """95 % bootstrap intervals (over flights) of the pooled error's p50 and p90: how far a
    percentile of a few hundred flights can be trusted."""
    from scipy.stats import bootstrap

    e = np.array([v[1] for v in r])
    parts = []
    for q in (50, 90):
        ci = bootstrap((e,), lambda x, axis, q=q: np.percentile(x, q, axis=axis), n_resamples=2000,
                       method="percentile", random_state=0).confidence_interval
        parts.append(f"p{q} {np.percentile(e, q):.3f} [{ci.low:.3f}, {ci.high:.3f}]")
    print(f"  all seeds pooled, {len(e)} flights: " + ", ".join(parts)
          + " (95 % bootstrap intervals over flights, 2000 resamples, seed 0)")


def reliability_table(r: list[tuple[Shape, float, float, bool]]) -> None:
    """The 2x2 table of the ``reliable`` flag against completion error > BAD_ERROR."""
    rel = np.array([v[3] for v in r])
    bad = np.array([v[1] > BAD_ERROR for v in r])
    print(f"\nReliability flag (default method) against completion error > {BAD_ERROR}")
    print(f"  {'':<14}{'error <= ' + str(BAD_ERROR):>16}{'error > ' + str(BAD_ERROR):>16}{'total':>8}")
    for flag in (True, False):
        sel = rel == flag
        print(f"  {'reliable' if flag else 'unreliable':<14}{np.sum(sel & ~bad):>16d}"
              f"{np.sum(sel & bad):>16d}{np.sum(sel):>8d}")
    if rel.any():
        print(f"  bad among reliable {np.mean(bad[rel]):.1%}; good fits kept reliable "
              f"{np.sum(rel & ~bad) / max(np.sum(~bad), 1):.1%}; bad among all {np.mean(bad):.1%}")
    for flag in (True, False):
        e = [v[1] for v in r if v[3] is flag]
        if e:
            print(f"  reliable={flag!s:<5} {len(e):>3} flights  error p50 {np.median(e):.3f}  "
                  f"p90 {np.percentile(e, 90):.3f}")


def timing_synthetic(seed: int, repeats: int = 15) -> None:
    """p50 fit + completion time on noisy synthetic helices of 300 and 1000 points: ours,
    ours with the old finite-difference box Jacobian, and the thesis's method, on the same
    helices, interleaved so machine load hits all three alike; ratios are per helix."""
    print(f"\nSynthetic helices (noise 5 cm, 250 deg, tilted): fit + completion, ms p50 over "
          f"{repeats}")
    print(f"{'n':>6} {'shape':<9}{'ours':>8}{'old box jac':>13}{'thesis':>9}"
          f"{'ours/old':>10}{'ours/thesis':>13}")
    for n in (300, 1000):
        rng = np.random.default_rng(seed)
        for shape in SHAPES:
            ours, old, thesis = [], [], []
            for _ in range(repeats):
                p = random_helix(rng, shape, t_ref_s=0.0)
                t = np.linspace(-math.radians(250) / p.angular_rate_radps, 0.0, n)
                x = p.positions_at(t) + rng.normal(scale=0.05, size=(n, 3))
                for kind, acc in (("analytic", ours), ("fd", old)):
                    _set_box_jacobian(kind)
                    t0 = time.thread_time()
                    complete_motion(t, x, shape)
                    acc.append(time.thread_time() - t0)
                _set_box_jacobian("analytic")
                t0 = time.thread_time()
                fit = fit_helix_thesis(t, x, shape)
                sample_by_arc_length(fit.params, 0.0, 2 * math.pi, 0.1)
                thesis.append(time.thread_time() - t0)
            o, d, th = (np.array(v) for v in (ours, old, thesis))
            print(f"{n:>6} {shape.value:<9}{1e3 * np.median(o):>8.1f}{1e3 * np.median(d):>13.1f}"
                  f"{1e3 * np.median(th):>9.1f}{np.median(o / d):>10.2f}{np.median(o / th):>13.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=12, help="flights per class")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", default=None,
                    help="comma-separated seeds (e.g. 0,1,2): the flight tables for each, "
                         "then a summary; overrides --seed")
    ap.add_argument("--pilot-style", default="steady",
                    help="simulated pilots' style: steady or intermittent (held out from the "
                         "calibration of reliable, which used steady pilots)")
    ap.add_argument("--ablation", action="store_true", help="also run without each new step")
    args = ap.parse_args()
    seeds = [int(v) for v in args.seeds.split(",")] if args.seeds else [args.seed]
    summary = {}
    for seed in seeds:
        t0 = time.perf_counter()
        cases = make_cases(args.n, seed, args.pilot_style)
        print(f"{len(cases)} simulated flights ({args.pilot_style} pilots, seed {seed}), cut after 200-300 deg; "
              f"flown in {time.perf_counter() - t0:.0f} s\n")
        print("Completion error (fraction of the orbit radius) and fit+completion time")
        rows: dict[str, list] = {}
        for name, kw in METHODS.items():
            rows[name] = [(c[0], *run_ours(c, **kw)) for c in cases]
        # What the assistant does when the scene knows the object: its axis centres the tilt
        # prior (AssistantConfig.scene_axis_prior_rad). Not what `complete` can do.
        rows["ours, object's axis known"] = [
            (c[0], *run_ours(c, fit_options=dict(up=c[6], tilt_prior_rad=KNOWN_AXIS_PRIOR_RAD)))
            for c in cases]
        rows["thesis (LM, PCA, t=angle)"] = [(c[0], *run_thesis(c)) for c in cases]
        table(rows)
        reliability_table(rows["ours lm (default)"])
        print("  the same fits with the wander gate:")
        reliability_table(rows["ours, wander gate"])
        summary[seed] = rows["ours lm (default)"]
        print()
    if len(seeds) > 1:
        print("Summary, default method: completion error p50/p90 per class and seed")
        pooled = [v for r in summary.values() for v in r]
        table({**{f"seed {s}": r for s, r in summary.items()}, "all seeds pooled": pooled})
        pooled_intervals(pooled)
        reliability_table(pooled)

    cones = [c for c in cases if c[0] is Shape.CONE]
    print(f"Cone radius model on the cone flights of seed {seeds[-1]} (ours, default solver): "
          "completion error")
    for model in ("linear", "exponential"):
        e = [run_ours(c, cone_model=model)[0] for c in cones]
        print(f"  {model:<12} p50 {np.median(e):.3f}  p90 {np.percentile(e, 90):.3f}  "
              f"mean {np.mean(e):.3f}")
    if args.ablation:
        print(f"\nAblation (default solver, all flights of seed {seeds[-1]}): completion error p50/p90")
        for name, kw in {"no re-timing": dict(retime=0), "no evidence test": dict(evidence=0.0),
                         "no up (cone, tilt)": dict(up=None)}.items():
            e = [run_ours(c, fit_options=kw)[0] for c in cases]
            print(f"  {name:<18} p50 {np.median(e):.3f}  p90 {np.percentile(e, 90):.3f}")
    timing_synthetic(args.seed)


if __name__ == "__main__":
    main()
