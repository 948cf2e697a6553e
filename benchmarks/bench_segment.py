"""What finding the orbit's start costs: the segmentation alone, and the recogniser that uses
it against another source tree's, on the same logs in one run.

    .venv/bin/python benchmarks/bench_segment.py --data DIR [--base SRC] [--files 120]

CPU time of this process (``time.thread_time``), so that other work on the machine inflates
it little. Per log of ``DIR``'s first ``--files`` motions (velocity commands):

* :func:`segment.orbit_span` (the arrays; the last knot, or every knot if the log ends off
  its orbit), per 1000 samples;
* :class:`segment.OrbitSegmenter` fed every sample (streaming), per sample;
* :func:`recognise.recognise_many` with the shipped model (what ``predict`` runs), per log,
  for this tree and for ``--base`` (by default ``/work/main/src``), each in its own process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent / "src"


def _logs(data: str, files: int):
    from autocomplete3d.dataset.io import load_dataset

    ms = load_dataset(data).motions[:files]
    return [(np.asarray(m.t, float), np.asarray(m.velocity, float)) for m in ms]


def _cpu(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.thread_time()
        fn()
        best = min(best, time.thread_time() - t0)
    return best


def worker(data: str, files: int) -> None:
    from autocomplete3d.recognise import default_classifier, recognise_many

    logs = _logs(data, files)
    clf = default_classifier()
    recognise_many(logs[:4], clf)  # warm up
    out = {"recognise_many_ms": 1e3 * _cpu(lambda: recognise_many(logs, clf)) / len(logs)}
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--base", default="/work/main/src")
    ap.add_argument("--files", type=int, default=120)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.data, args.files)
        return
    sys.path.insert(0, str(HERE))
    from autocomplete3d.segment import OrbitSegmenter, orbit_span

    logs = _logs(args.data, args.files)
    samples = sum(len(t) for t, _ in logs)
    span = _cpu(lambda: [orbit_span(t, v) for t, v in logs])
    seg = OrbitSegmenter()

    def stream():
        for t, v in logs:
            seg.reset()
            for ti, vi in zip(t, v, strict=True):
                seg.step(ti, vi)

    streamed = _cpu(stream, repeat=1)
    runs = {}
    for name, src in (("base", args.base), ("this", str(HERE))):
        cmd = [sys.executable, __file__, "--worker", "--data", args.data, "--files", str(args.files)]
        done = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=src), capture_output=True,
                              text=True, check=True)
        runs[name] = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"\n## {len(logs)} logs of {args.data}, {samples / len(logs):.0f} samples each on average"
          " (CPU time)\n")
    print(f"orbit_span (arrays)            {1e3 * span / samples * 1000:8.3f} ms per 1000 samples")
    print(f"OrbitSegmenter.step            {1e6 * streamed / samples:8.1f} us per sample")
    for name, r in runs.items():
        src = args.base if name == "base" else HERE
        print(f"recognise_many, {name:<5}         {r['recognise_many_ms']:8.2f} ms per log  ({src})")


if __name__ == "__main__":
    main()
