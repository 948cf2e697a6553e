"""Weaving pilots: when can a completion be offered, and is it closer to the intended orbit
than the pilot's own flying? The fixed reliability thresholds against the wander gate
(``ReliabilityConfig(wander_gate=True)``), side by side in one run, per pilot style, on the
study seeds the gate was chosen on and on held-out ones.

    .venv/bin/python benchmarks/bench_weaving.py [--styles intermittent,steady]
        [--tuned 0,1,2,3,4] [--held-out 5,6,7,8,9]

For each study plan (``autocomplete3d study``'s cohort for that seed and pilot style) the
manual flights are flown again and cut every 20 deg of orbit from 120 deg (while at least a
fifth of the revolution is left). At each cut the assistant's fit (told the object's axis and
axis line, as ``AssistantConfig.scene_axis_prior_rad`` / ``scene_centre_prior_m``) completes
the rest of the revolution. A gate offers at the first cut it accepts (the assistant refits as
the pilot flies); the table gives, per gate, the flights offered, how many of those
completions are closer to the intended orbit than the pilot's own flying over the same span
(``study.trials.orbit_span_error``, the study's ``pilot_span_error``), the errors of both
(completion error over the radius, p50 / p90) and the median cut.

Two reference rows bound what any fit of the partial motion can do: the true orbit shape and
pose with the pilot's mean standoff and height offset fitted (what the wander's bias alone
leaves: "mean offsets"), and the same with the pilot's climb fitted too ("mean path": a
perfect recovery of the pilot's mean path; the climb a weaving pilot realises over a partial
turn is not the one intended), both at the 220 deg cut.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

CUTS_DEG = tuple(range(120, 300, 20))
MIN_REST_REV = 0.2
BAD = 0.25


def _flights(style: str, seed: int):
    from autocomplete3d.sim.runner import fly
    from autocomplete3d.sim.vehicle import PRESETS
    from autocomplete3d.study.plan import StudyConfig, make_plan

    cfg = StudyConfig(seed=seed, pilot_style=style)
    plan = make_plan(cfg)
    return [(spec, fly(spec.task, plan.pilot(spec), vehicle_params=PRESETS[cfg.vehicle],
                       seed=spec.seeds["manual"], max_time_s=cfg.max_time_s))
            for spec in plan.trials]


def _mean_path(task, x: np.ndarray, angles: np.ndarray, climb: bool) -> np.ndarray:
    """The true orbit with the pilot's mean standoff and height offset (and climb offset if
    ``climb``) over the partial motion ``x``, at orbit ``angles``."""
    phi = task.orbit_angle(x)
    pose = task.primitive.pose

    def at(p, ph):
        dh = p[1] + (p[2] * (ph - phi[-1]) if climb else 0.0)
        return pose.world_from_local(task.local_point(ph, max(task.standoff_m + p[0], 0.05), dh))

    r = least_squares(lambda p: (at(p, phi) - x).ravel(), np.zeros(3 if climb else 2))
    return at(r.x, angles)


def _cuts(spec, f):
    """Rows per cut of one flight: the scene fit's completion error, the pilot's own error
    over the same span, and what each gate says."""
    from autocomplete3d.complete import complete_motion, completion_error
    from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD
    from autocomplete3d.geometry.reliability import ReliabilityConfig
    from autocomplete3d.study.trials import _error_over_span

    task = spec.task
    pose = task.primitive.pose
    scene = dict(up=pose.rotation[:, 2], tilt_prior_rad=KNOWN_AXIS_PRIOR_RAD,
                 axis_point=np.asarray(pose.position, dtype=float), axis_point_sigma_m=0.1)
    gate = ReliabilityConfig(wander_gate=True)
    rows = []
    for cut in CUTS_DEG:
        i = int(np.searchsorted(f.orbit_angle, math.radians(cut)))
        if i >= len(f.t) - 5:
            break
        phi0 = float(f.orbit_angle[i])
        rest = 1.0 - phi0 / task.total_angle_rad
        if rest < MIN_REST_REV:
            break
        angles = np.linspace(phi0, phi0 + 2 * math.pi * rest, 2000)
        intended = task.intended_path(angles)
        radius = task.mean_axis_distance_m(intended)
        t, x = f.t[: i + 1], f.position[: i + 1]
        c = complete_motion(t, x, spec.shape, revolutions=rest, fit_options=scene)
        fit_g = complete_motion(t, x, spec.shape, revolutions=rest,
                                fit_options=dict(scene, config=gate)).fit
        sel = (f.orbit_angle >= phi0) & (f.orbit_angle <= task.total_angle_rad)
        pilot = (_error_over_span(task, f.position[sel], phi0, task.total_angle_rad)
                 if sel.sum() >= 2 else math.nan)
        rows.append(dict(
            cut=cut, err=completion_error(c.positions, intended, radius), pilot=pilot,
            fixed=c.fit.reliable, wander=fit_g.reliable,
            bias=completion_error(_mean_path(task, x, angles, False), intended, radius),
            mean_path=completion_error(_mean_path(task, x, angles, True), intended, radius)))
    return rows


def _gates(rows_by_flight, n_flights: int) -> dict[str, tuple]:
    out = {}
    gates = {"fixed thresholds (default)": lambda r: r["fixed"],
             "wander gate": lambda r: r["wander"],
             "any fit from 140 deg": lambda r: r["cut"] >= 140,
             "any fit from 220 deg": lambda r: r["cut"] >= 220}
    for name, g in gates.items():
        picked = [next((r for r in rows if g(r)), None) for rows in rows_by_flight]
        picked = [r for r in picked if r is not None]
        out[name] = picked
    for name, key in (("true pose, pilot's mean offsets", "bias"),
                      ("true pose, pilot's mean path", "mean_path")):
        picked = [next((r for r in rows if r["cut"] >= 220), None) for rows in rows_by_flight]
        out[name + ", 220 deg"] = [dict(r, err=r[key]) for r in picked if r is not None]
    return {k: (v, n_flights) for k, v in out.items()}


def _print(title: str, table: dict[str, tuple]) -> None:
    print(f"\n{title}")
    print(f"{'offer at the first cut where':<46}{'offered':>9}{'closer':>8}{'bad':>5}"
          f"{'error p50/p90':>15}{'pilot p50/p90':>15}{'cut p50':>9}")
    for name, (rows, n) in table.items():
        if not rows:
            print(f"{name:<46}{0:>5}/{n:<3}")
            continue
        e = np.array([r["err"] for r in rows])
        p = np.array([r["pilot"] for r in rows])
        closer = int(np.sum(e < p))
        print(f"{name:<46}{len(rows):>5}/{n:<3}{closer:>8}{int(np.sum(e > BAD)):>5}"
              f"{np.median(e):>9.3f}/{np.percentile(e, 90):<5.3f}"
              f"{np.nanmedian(p):>9.3f}/{np.nanpercentile(p, 90):<5.3f}"
              f"{np.median([r['cut'] for r in rows]):>9.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--styles", default="intermittent,steady")
    ap.add_argument("--tuned", default="0,1,2,3,4", help="study seeds the gate was chosen on")
    ap.add_argument("--held-out", default="5,6,7,8,9", help="study seeds held out")
    args = ap.parse_args()
    groups = {"tuned": [int(s) for s in args.tuned.split(",") if s],
              "held out": [int(s) for s in args.held_out.split(",") if s]}
    print("Weaving pilots: offers by gate, completions against the pilots' own flying "
          "(closer: completion error < pilot_span_error; bad: error > 0.25)")
    for style in args.styles.split(","):
        for group, seeds in groups.items():
            if not seeds:
                continue
            per_flight, n = [], 0
            for seed in seeds:
                for spec, f in _flights(style, seed):
                    per_flight.append(_cuts(spec, f))
                    n += 1
            _print(f"## {style} pilots, {group} study seeds {','.join(map(str, seeds))} "
                   f"({n} manual flights)", _gates(per_flight, n))


if __name__ == "__main__":
    main()
