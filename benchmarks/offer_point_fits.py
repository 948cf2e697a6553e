"""How good the fits are where the assistant offers: a study plan's manual flights replayed.

    .venv/bin/python benchmarks/offer_point_fits.py [--pilot-style steady|intermittent] [--seed 0]

The manual flights of the study plan (``autocomplete3d study``'s cohort, shapes and seeds for
``--seed`` and ``--pilot-style``) are flown again and their joystick commands streamed through
the shipped recogniser (:func:`recognise.recognise_many`, never committing, so every decision
is kept). At the first decision where it is sure of a round orbit (p(cylinder) + p(cone) at
least ``--threshold``) or of a box, each flight is cut and the rest of its revolution
completed, side by side:

* the project's fit (:func:`complete.complete_motion` with the true shape);
* a Hyper circle fit of the horizontal positions with a climb linear in the angle (the axis
  taken vertical, as the study's objects stand);
* the same circle about the obstacle's true centre, at the pilot's mean distance (what knowing
  the obstacle would give);
* the project's fit told the object's axis (as the assistant is, ``scene_axis_prior_rad``) and
  also its axis line, with a prior of each ``--centre-sigma`` (m) on the offset
  (``AssistantConfig.scene_centre_prior_m``); for these, how many fits are flagged reliable
  (the assistant offers only those) and how many of them are bad (> 0.25).

Errors are :func:`complete.completion_error` against the intended orbit over the rest of the
revolution, over its radius. Then the project's fit at fixed cuts (140-260° of orbit): median
and p90 error, how many fits are flagged reliable and how many of those are bad (> 0.25).

All figures are from simulated pilots.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def _intended(task, phi0: float) -> tuple[np.ndarray, float, float]:
    rest = 1.0 - phi0 / task.total_angle_rad
    intended = task.intended_path(np.linspace(phi0, phi0 + 2 * math.pi * rest, 2000))
    return intended, task.mean_axis_distance_m(intended), rest


def _circle_completion(x: np.ndarray, cx: float, cy: float, r: float, rest: float) -> np.ndarray:
    ang = np.unwrap(np.arctan2(x[:, 1] - cy, x[:, 0] - cx))
    climb = np.linalg.lstsq(np.c_[ang, np.ones_like(ang)], x[:, 2], rcond=None)[0]
    th = ang[-1] + np.sign(ang[-1] - ang[0]) * np.linspace(0.0, 2 * math.pi * rest, 500)
    return np.c_[cx + r * np.cos(th), cy + r * np.sin(th), climb[0] * th + climb[1]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pilot-style", default="steady", choices=["steady", "intermittent"])
    ap.add_argument("--seed", type=int, default=0, help="study seed")
    ap.add_argument("--threshold", type=float, default=0.9)
    ap.add_argument("--centre-sigma", type=float, nargs="*", default=[0.1, 0.3],
                    help="priors (m) on the axis line's offset from the object's to compare")
    args = ap.parse_args()

    from tqdm import tqdm

    from autocomplete3d.complete import complete_motion, completion_error
    from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD
    from autocomplete3d.geometry.init import circle_fit_hyper
    from autocomplete3d.recognise import RecogniserConfig, default_classifier, recognise_many
    from autocomplete3d.sim.runner import fly
    from autocomplete3d.sim.vehicle import PRESETS
    from autocomplete3d.study.plan import StudyConfig, make_plan
    from autocomplete3d.types import Shape

    cfg = StudyConfig(seed=args.seed, pilot_style=args.pilot_style)
    plan = make_plan(cfg)
    flights = []
    for spec in tqdm(plan.trials, desc="manual flights", unit="flight"):
        flights.append((spec, fly(spec.task, plan.pilot(spec), vehicle_params=PRESETS[cfg.vehicle],
                                  seed=spec.seeds["manual"], max_time_s=cfg.max_time_s)))
    decisions = recognise_many([(f.t, f.command_world) for _, f in flights], default_classifier(),
                               RecogniserConfig(threshold=1.0))
    errs: dict[str, list[float]] = {"this project's fit": [],
                                    "the same, told the object's axis": [],
                                    "Hyper circle, vertical axis": [],
                                    "circle about the true centre": []}
    told = ["the same, told the object's axis"] + [
        f"the same, and its axis line ({s:g} m)" for s in args.centre_sigma]
    errs.update({name: [] for name in told[1:]})
    reliable = {name: [] for name in told}
    arcs = []
    for (spec, f), res in zip(flights, decisions, strict=True):
        hit = next((r for r in res.recognitions if r.probabilities[0] + r.probabilities[1]
                    >= args.threshold or r.probabilities[2] >= args.threshold), None)
        if hit is None:
            continue
        i = hit.index
        intended, radius, rest = _intended(spec.task, float(f.orbit_angle[i]))
        arcs.append(math.degrees(f.orbit_angle[i]))
        t, x = f.t[: i + 1], f.position[: i + 1]
        c = complete_motion(t, x, spec.shape, revolutions=rest)
        errs["this project's fit"].append(completion_error(c.positions, intended, radius))
        # What the assistant fits when its scene knows the object (scene_axis_prior_rad).
        known = dict(up=spec.task.primitive.pose.rotation[:, 2],
                     tilt_prior_rad=KNOWN_AXIS_PRIOR_RAD)
        centre = spec.task.primitive.pose.world_from_local(np.zeros((1, 3)))[0]
        for name, sigma in zip(told, [None, *args.centre_sigma], strict=True):
            line = {} if sigma is None else dict(axis_point=centre, axis_point_sigma_m=sigma)
            c = complete_motion(t, x, spec.shape, revolutions=rest, fit_options=known | line)
            errs[name].append(completion_error(c.positions, intended, radius))
            reliable[name].append(bool(c.fit.reliable))
        for name, circle in (("Hyper circle, vertical axis", circle_fit_hyper(x[:, :2])),
                             ("circle about the true centre", (centre[0], centre[1], float(
                                 np.mean(np.hypot(x[:, 0] - centre[0], x[:, 1] - centre[1])))))):
            errs[name].append(completion_error(_circle_completion(x, *circle, rest), intended,
                                               radius))
    n = len(plan.trials)
    print(f"\n## Fits where the assistant would offer: study plan seed {args.seed}, "
          f"{args.pilot_style} simulated pilots, {n} manual flights")  # fmt: skip
    print(f"sure of a round orbit or a box (>= {args.threshold}) in {len(arcs)} of {n}, after a "
          f"median {np.median(arcs):.0f}° of orbit")  # fmt: skip
    print(f"\n{'completion of the rest of the revolution':<42}{'p50':>8}{'p90':>8}"
          f"{'reliable':>10}{'bad among reliable':>20}")  # fmt: skip
    for name, e in errs.items():
        line = f"{name:<42}{np.median(e):>8.3f}{np.percentile(e, 90):>8.3f}"
        if name in reliable:
            rel = np.array(reliable[name])
            bad = int(np.sum(rel & (np.array(e) > 0.25)))
            line += f"{int(rel.sum()):>10}{bad:>12} ({bad / max(int(rel.sum()), 1):.0%})"
        print(line)
    print(f"\n{'cut':>5}{'p50':>8}{'p90':>8}{'reliable':>10}{'bad among reliable':>20}")
    for arc in (140, 160, 180, 200, 230, 260):
        e, rel, bad = [], 0, 0
        for spec, f in flights:
            i = int(np.searchsorted(f.orbit_angle, math.radians(arc)))
            if i >= len(f.t) - 5:
                continue
            intended, radius, rest = _intended(spec.task, float(f.orbit_angle[i]))
            c = complete_motion(f.t[: i + 1], f.position[: i + 1], Shape(spec.shape),
                                revolutions=rest)
            e.append(completion_error(c.positions, intended, radius))
            rel += c.fit.reliable
            bad += bool(c.fit.reliable and e[-1] > 0.25)
        print(f"{arc:>4}°{np.median(e):>8.3f}{np.percentile(e, 90):>8.3f}{rel:>10}"
              f"{bad:>12} ({bad / max(rel, 1):.0%})")  # fmt: skip


if __name__ == "__main__":
    main()
