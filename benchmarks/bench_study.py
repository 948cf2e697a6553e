"""Study throughput: trials per second in one process, in local processes and on a local Ray.

Each backend runs the same plan (``--pilots`` x ``--trials`` trials, each flown manually and
assisted) and the table shows the wall time, the trials per second, the CPU seconds the
workers spent per trial, and whether the results equal the single-process run's. The Ray row
includes starting the local Ray (timed separately too). On a shared machine the wall times
depend on the load; the CPU seconds per trial do not, so the last line estimates the wall
time of the thesis-sized study (14 x 5 trials) on two free cores from them.

Usage::

    .venv/bin/python benchmarks/bench_study.py --pilots 2 --trials 2 --workers 2
    .venv/bin/python benchmarks/bench_study.py --pilots 4 --trials 5 --workers 2 --no-ray
"""

from __future__ import annotations

import argparse
import os
import time

from autocomplete3d.study.backends import load_classifier, run_study
from autocomplete3d.study.plan import StudyConfig, make_plan


def _rows(results) -> list:
    return [[r.to_row() for r in res.records] for res in results]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pilots", type=int, default=2)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--model", default=None, help="classifier directory (default: shipped)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    args = ap.parse_args()

    plan = make_plan(StudyConfig(n_pilots=args.pilots, n_trials=args.trials, seed=args.seed))
    n = len(plan.trials)
    load_classifier(args.model)
    print(f"{n} trials ({2 * n} flights), seed {args.seed}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}")
    runs = [("in-process", "local", 1), (f"local x{args.workers}", "local", args.workers)]
    if not args.no_ray:
        runs.append((f"ray x{args.workers}", "ray", args.workers))
    ref = None
    print(f"{'backend':<14} {'wall s':>8} {'trials/s':>9} {'CPU s/trial':>12} {'same':>5}")
    cpu_per_trial = None
    for name, backend, workers in runs:
        t0 = time.perf_counter()
        res = run_study(plan, workers=workers, backend=backend, model=args.model,
                        progress=False)
        wall = time.perf_counter() - t0
        cpu = sum(r.cpu_s for r in res) / n
        same = "-" if ref is None else ("yes" if _rows(res) == ref else "NO")
        ref = _rows(res) if ref is None else ref
        cpu_per_trial = cpu if cpu_per_trial is None else cpu_per_trial
        print(f"{name:<14} {wall:8.1f} {n / wall:9.3f} {cpu:12.2f} {same:>5}")
    if not args.no_ray:
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        print(f"(starting a local Ray alone: {time.perf_counter() - t0:.1f} s)")
        ray.shutdown()
    print(f"estimate for 14 x 5 = 70 trials on 2 free cores: "
          f"{70 * cpu_per_trial / 2:.0f} s (CPU s/trial of the in-process run)")


if __name__ == "__main__":
    main()
