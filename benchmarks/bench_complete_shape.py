"""``complete`` without ``--shape`` against ``complete --shape <true shape>`` and against
``predict --whole``, on held-out simulated flights, one run.

Each motion of a dataset (``autocomplete3d dataset generate``; default ``--n 200 --seed 2``,
pilots the shipped model never saw) is cut after 200-300 degrees of true orbit travel (seeded
uniform draw), as ``benchmarks/bench_fit.py`` cuts its flights. Columns:

- ``picked``: the shape ``complete`` picks from the cut positions
  (:func:`~autocomplete3d.complete_logs.complete_positions`, the round-box rule included);
- ``predict --whole (cut)``: the label ``predict --whole`` gives the cut velocity commands,
  the same motion (:func:`~autocomplete3d.recognise.classify_whole` with the sample times,
  what ``predict --whole`` calls); ``(full)``: the whole flight's commands, which see more
  of the orbit than ``complete`` does;
- completion error (symmetric mean nearest distance between the one-revolution completion
  and the intended orbit over the next revolution, over its mean radius:
  :func:`~autocomplete3d.complete.completion_error`) of the picked shape and of the true one.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_complete_shape.py \
        [--data /work/data/cli200] [--seed 0] [--limit N]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from autocomplete3d.complete import completion_error  # noqa: E402
from autocomplete3d.complete_logs import complete_positions, is_round_box  # noqa: E402
from autocomplete3d.dataset.io import load_dataset  # noqa: E402
from autocomplete3d.recognise import classify_whole, default_classifier  # noqa: E402
from autocomplete3d.types import SHAPES  # noqa: E402


def run(data: str, seed: int, limit: int | None) -> list[dict]:
    """One row per usable motion: its true shape, the three labels and the two errors."""
    ds = load_dataset(data)
    rng = np.random.default_rng(seed)
    clf = default_classifier()
    rows = []
    for k, m in enumerate(ds):
        if limit is not None and k >= limit:
            break
        cut = math.radians(rng.uniform(200.0, 300.0))
        i = int(np.searchsorted(m.orbit_angle, cut))
        if i >= len(m.t) - 1 or i < 20:
            continue
        t, x = m.t[: i + 1], m.position[: i + 1]
        task = m.task()
        phi0 = float(m.orbit_angle[i])
        intended = task.intended_path(np.linspace(phi0, phi0 + 2 * math.pi, 3000))
        radius = task.mean_axis_distance_m(intended)
        t0 = time.thread_time()
        picked, pick = complete_positions(t, x, classifier=clf)
        dt = time.thread_time() - t0
        true, _ = complete_positions(t, x, m.shape)
        whole_cut = classify_whole(m.velocity[: i + 1], clf, t=t)
        whole_full = classify_whole(m.velocity, clf, t=m.t)
        rows.append(dict(
            shape=m.shape, picked=picked.fit.params.shape, committed=pick.committed,
            whole_cut=SHAPES[int(np.argmax(whole_cut))],
            whole_full=SHAPES[int(np.argmax(whole_full))],
            err_picked=completion_error(picked.positions, intended, radius),
            err_true=completion_error(true.positions, intended, radius),
            true_round_box=m.shape.value == "box" and is_round_box(true.fit.params),
            time_s=dt))
    return rows


def table(rows: list[dict]) -> None:
    print(f"{'true shape':<11}{'n':>4}{'picked':>9}{'whole cut':>11}{'whole full':>12}"
          f"{'err picked p50/mean':>22}{'err true p50/mean':>20}{'ratio p50/mean':>17}")
    for name, sel in [*((s.value, [r for r in rows if r["shape"] is s]) for s in SHAPES),
                      ("all", rows)]:
        if not sel:
            continue
        acc = {k: np.mean([r[k] is r["shape"] for r in sel]) for k in
               ("picked", "whole_cut", "whole_full")}
        ep = np.array([r["err_picked"] for r in sel])
        et = np.array([r["err_true"] for r in sel])
        print(f"{name:<11}{len(sel):>4}{acc['picked']:>9.3f}{acc['whole_cut']:>11.3f}"
              f"{acc['whole_full']:>12.3f}{np.median(ep):>13.4f}/{ep.mean():<8.4f}"
              f"{np.median(et):>11.4f}/{et.mean():<8.4f}"
              f"{np.median(ep) / np.median(et):>9.3f}/{ep.mean() / et.mean():<7.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="/work/data/cli200", help="dataset directory")
    ap.add_argument("--seed", type=int, default=0, help="seed of the cut angles")
    ap.add_argument("--limit", type=int, default=None, help="at most this many motions")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = run(args.data, args.seed, args.limit)
    print(f"{len(rows)} motions of {args.data}, cut after 200-300 deg (seed {args.seed}); "
          f"{time.perf_counter() - t0:.0f} s\n")
    print("Right shape (fraction) and completion error (fraction of the orbit radius)")
    table(rows)
    committed = [r for r in rows if r["committed"]]
    print(f"\npicked by the streaming recogniser's commit: {len(committed)} "
          f"(right {np.mean([r['picked'] is r['shape'] for r in committed]):.3f}), "
          f"by the whole partial motion with its evidence: {len(rows) - len(committed)}")
    print(f"true boxes whose box fit is a circle (flagged unreliable): "
          f"{sum(r['true_round_box'] for r in rows)} of "
          f"{sum(r['shape'].value == 'box' for r in rows)}")
    print(f"pick + fit + completion time p50 {1e3 * np.median([r['time_s'] for r in rows]):.0f} "
          "ms (thread CPU time)")


if __name__ == "__main__":
    main()
