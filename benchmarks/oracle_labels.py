"""What perfect recognition would buy a study cohort: the assistant told the true shape.

    .venv/bin/python benchmarks/oracle_labels.py [--pilot-style intermittent] [--seed 0]
        [--workers 2]

The study plan of ``--seed`` and ``--pilot-style`` (``autocomplete3d study``'s cohort, shapes
and seeds) is flown both ways, side by side in one run, with the assistant's recogniser
classifying by:

* the shipped classifier, the default reliability thresholds (what ``study`` does);
* an oracle: the true shape with probability 1 at every decision, so the recogniser commits
  at its first decision (after the second change point), at the same time the shipped
  model would first decide;
* the oracle with relaxed reliability (rms residual up to 15 % of the size, spread up to
  20 %, at least 200° flown): offers that the default refuses as unreliable.

For each: the reductions of time, distance and total turning against the manual flights,
collisions, accepted offers and the completions' error as flown. All from simulated pilots.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

#: The relaxed reliability of the third row (see the module docstring).
RELAXED = dict(max_rmse_ratio=0.15, max_completion_std_rel=0.20, min_arc_rad=math.radians(200))


class OracleClassifier:
    """Says ``shape`` with probability 1, whatever the motion."""

    def __init__(self, shape) -> None:
        from autocomplete3d.types import SHAPES

        self.p = np.eye(len(SHAPES))[SHAPES.index(shape)]

    def predict_proba(self, motions) -> np.ndarray:
        return np.tile(self.p, (len(motions), 1))


def _job(args):
    plan, k, mode = args
    from autocomplete3d.assistant import AssistantConfig
    from autocomplete3d.geometry.fit import ReliabilityConfig
    from autocomplete3d.recognise import default_classifier
    from autocomplete3d.study.trials import run_trial

    spec = plan.trials[k]
    clf = default_classifier() if mode == "shipped" else OracleClassifier(spec.shape)
    acfg = None
    if mode == "oracle, relaxed reliability":
        acfg = AssistantConfig(completion_speed_mps=plan.config.completion_speed_mps,
                               offer_round=plan.config.round_offers,
                               reliability=ReliabilityConfig(**RELAXED))
    return run_trial(spec, plan.pilot(spec), plan.config, clf, acfg)


def main() -> None:
    import multiprocessing as mp

    from tqdm import tqdm

    from autocomplete3d.study.plan import StudyConfig, make_plan
    from autocomplete3d.study.report import analyse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pilot-style", default="intermittent", choices=["steady", "intermittent"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    plan = make_plan(StudyConfig(seed=args.seed, pilot_style=args.pilot_style))
    modes = ("shipped", "oracle", "oracle, relaxed reliability")
    jobs = [(plan, k, m) for m in modes for k in range(len(plan.trials))]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        done = list(tqdm(pool.imap(_job, jobs), total=len(jobs), desc="trials", unit="trial"))
    n = len(plan.trials)
    print(f"\n## Study plan seed {args.seed}, {args.pilot_style} simulated pilots, {n} trials "
          f"(each flown manually and assisted)")  # fmt: skip
    print(f"{'recogniser':<30}{'time':>8}{'distance':>10}{'turning':>9}{'collisions m/a':>16}"
          f"{'accepted':>10}{'completion p50/p90':>20}")
    for j, mode in enumerate(modes):
        res = done[j * n:(j + 1) * n]
        recs = [r for tr in res for r in tr.records]
        s = analyse(recs)
        red = {k: 100 * s["metrics"][k]["reduction"] for k in ("time_s", "distance_m",
                                                               "smoothness_rad")}
        ass = [r for r in recs if r.condition == "assisted"]
        ce = [r.completion_error for r in ass if r.completion_error is not None]
        ces = f"{np.median(ce):.3f}/{np.percentile(ce, 90):.3f}" if ce else "-"
        print(f"{mode:<30}{-red['time_s']:>+7.1f}%{-red['distance_m']:>+9.1f}%"
              f"{-red['smoothness_rad']:>+8.1f}%"
              f"{s['collisions']['manual']:>10} / {s['collisions']['assisted']:<3}"
              f"{sum(r.accepted for r in ass):>10}{ces:>20}")
    print("\n(change of the assisted mean against the manual one: negative is better)")


if __name__ == "__main__":
    main()
