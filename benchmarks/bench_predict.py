"""What `autocomplete3d predict` costs per file: the batched command against streaming.

    .venv/bin/python benchmarks/bench_predict.py [--data DIR] [--files 100] [--seed 0]

The logs are the velocity columns of the first ``--files`` motions of a dataset (``--data``,
from ``autocomplete3d dataset generate``), or, without it, of a dataset of simulated pilots
generated into a temporary directory with ``--seed``. Printed side by side, in one run:

* the command in fresh processes: one file, then all of them; the cost per extra file is
  the difference over ``files - 1`` (model loading counted once); in one process
  (``--workers 1``, as before worker processes) and as by default (one worker per usable
  CPU), the runs interleaved, with the CPU time of each (all its processes), how many
  cores other processes kept busy meanwhile, and a check that both print the same bytes;
* in process, per file: reading (Arrow's CSV reader, by :func:`logs.read_velocity_log`,
  against NumPy's ``loadtxt``, with a check that both give the same doubles), then recognition by :func:`recognise.recognise` (the
  definition: a loop over ``Recogniser.step``, as live) against
  :func:`recognise.recognise_many` (what the command runs), with the ratio, and a check
  that both give the same labels, decisions and change points.

Timings taken while the machine is busy are inflated: compare the columns of one run. The
workers' wall time needs a free second core: with another process keeping one busy it is no
better than one process's.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _write_logs(data: Path, n: int, out: Path) -> list[str]:
    from autocomplete3d.dataset.io import load_dataset

    motions = sorted(load_dataset(data).motions, key=lambda m: m.id)[:n]
    if len(motions) < n:
        raise SystemExit(f"{data} has {len(motions)} motions; --files asks for {n}")
    paths = []
    for m in motions:
        p = out / f"{m.id}.csv"
        rows = (",".join(repr(float(x)) for x in (t, *v))
                for t, v in zip(m.t.tolist(), m.velocity.tolist(), strict=True))
        p.write_text("t,vx,vy,vz\n" + "\n".join(rows) + "\n")
        paths.append(str(p))
    return paths


def _machine_busy_s() -> float:
    """CPU seconds all processes of the machine have used since boot (Linux; else NaN)."""
    try:
        with open("/proc/stat") as f:
            ticks = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return math.nan
    return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")  # not idle, iowait


def _run(paths: list[str], options: list[str]) -> tuple[float, float, bytes, float]:
    """Wall time s, CPU time s (the command and its workers), output, and how many cores
    other processes kept busy meanwhile (a second core taken by them makes the workers'
    wall time meaningless)."""
    cmd = [sys.executable, "-m", "autocomplete3d", "predict", "--json", *options, *paths]
    before, busy = resource.getrusage(resource.RUSAGE_CHILDREN), _machine_busy_s()
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True).stdout
    wall = time.perf_counter() - t0
    after, busy = resource.getrusage(resource.RUSAGE_CHILDREN), _machine_busy_s() - busy
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu, out, max(0.0, busy - cpu) / wall


#: The command lines compared: the old path (everything in one process), then the default.
_PATHS = {"one process (--workers 1)": ["--workers", "1"], "default": []}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=None, help="dataset directory")
    ap.add_argument("--files", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0, help="seed of the generated dataset")
    ap.add_argument("--repeat", type=int, default=3, help="command runs (median)")
    args = ap.parse_args()

    from autocomplete3d.logs import read_velocity_log
    from autocomplete3d.recognise import default_classifier, recognise, recognise_many

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = args.data
        source = f"dataset {data}"
        if data is None:
            data = tmp / "data"
            print(f"generating {args.files} simulated motions (seed {args.seed}) ...", flush=True)
            subprocess.run(
                [sys.executable, "-m", "autocomplete3d", "dataset", "generate", "--n",
                 str(args.files), "--seed", str(args.seed), "--out", str(data)],
                check=True, capture_output=True,
            )  # fmt: skip
            source = f"simulated pilots, `dataset generate --n {args.files} --seed {args.seed}`"
        logs_dir = tmp / "logs"
        logs_dir.mkdir()
        paths = _write_logs(data, args.files, logs_dir)

        runs: dict[str, list] = {name: [] for name in _PATHS}
        for _ in range(args.repeat):  # interleaved, so a busy spell hits both alike
            for name, options in _PATHS.items():
                runs[name].append((_run(paths[:1], options), _run(paths, options)))

        clf = default_classifier()
        read_velocity_log(paths[0])  # warm up: the reader's imports
        t0 = time.perf_counter()
        logs = [read_velocity_log(p) for p in paths]
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()  # the baseline: NumPy's reader, as read_velocity_log was
        plain = [np.loadtxt(p, delimiter=",", skiprows=1, usecols=(0, 1, 2, 3)) for p in paths]
        t_numpy = time.perf_counter() - t0
        exact = sum(
            np.array_equal(a[:, 0], lg.t) and np.array_equal(a[:, 1:], lg.values)
            for a, lg in zip(plain, logs, strict=True)
        )
        recognise_many([(lg.t, lg.values) for lg in logs[:2]], clf)  # warm up
        t0 = time.perf_counter()
        streamed = [recognise(lg.t, lg.values, clf) for lg in logs]
        t_stream = time.perf_counter() - t0
        t0 = time.perf_counter()
        batched = recognise_many([(lg.t, lg.values) for lg in logs], clf)
        t_many = time.perf_counter() - t0

    same = sum(
        (a.label, a.decided_at, a.change_points) == (b.label, b.decided_at, b.change_points)
        for a, b in zip(streamed, batched, strict=True)
    )
    n = len(paths)
    samples = np.median([len(lg) for lg in logs])
    decisions = np.mean([len(r.recognitions) for r in batched])
    per = 1e3 / n
    print(f"\n## `predict` over {n} files ({source}); median {samples:.0f} samples and "
          f"{decisions:.1f} decisions per file")  # fmt: skip
    print(f"\n{'command, fresh process':<28}{'1 file':>8}{n:>5} files{'per extra file':>16}"
          f"{'CPU per extra file':>20}{'others busy':>13}")  # fmt: skip
    outputs = set()
    for name, pairs in runs.items():
        one = float(np.median([a[0] for a, _ in pairs]))
        every = float(np.median([b[0] for _, b in pairs]))
        extra = np.median([(b[0] - a[0]) / (n - 1) for a, b in pairs]) * 1e3
        cpu = np.median([(b[1] - a[1]) / (n - 1) for a, b in pairs]) * 1e3
        others = np.median([b[3] for _, b in pairs])
        outputs |= {b[2] for _, b in pairs}
        print(f"{name:<28}{one:>6.2f} s{every:>9.2f} s{extra:>13.1f} ms{cpu:>17.1f} ms"
              f"{others:>7.2f} cores")  # fmt: skip
    print(f"same output from every run: {'yes' if len(outputs) == 1 else 'NO'}; 'others busy': "
          f"cores other processes used during the {n}-file runs (median)")  # fmt: skip
    print(f"\n{'in process, per file':<34}{'streaming (step loop)':>22}{'batched':>10}{'ratio':>8}")
    print(f"{'reading the CSV':<34}{t_read * per:>19.1f} ms{t_read * per:>7.1f} ms")
    print(f"{'  NumPy loadtxt instead':<34}{t_numpy * per:>19.1f} ms{'':>10}"
          f"{t_numpy / t_read:>7.1f}x  (the same doubles for {exact} of {n})")
    print(f"{'recognition':<34}{t_stream * per:>19.1f} ms{t_many * per:>7.1f} ms"
          f"{t_stream / t_many:>7.1f}x")  # fmt: skip
    print(f"same label, decision and change points: {same} of {n}")


if __name__ == "__main__":
    main()
