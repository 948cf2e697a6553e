"""Dataset layouts side by side: one CSV per motion (schema version 1) against Parquet (2).

For each dataset given (either layout; by default ``dataset generate --n 200 --seed 2``,
generated into ``--work``), the motions are written in both layouts and each is measured:

- MB on disk (the files' sizes);
- seconds to ``load_dataset`` (the best of ``--repeats``);
- seconds to write: the CSV layout by ``export_dataset(..., "csv")`` (every cell in Python's
  shortest round-trip form; buffered, where the version-1 writer also flushed every row), the
  Parquet layout as ``dataset generate`` writes it (``MotionWriter.write_flight`` and ``close``
  per motion: one part file each, then ``compact_dataset``).

It also checks that both layouts load to the same doubles (every array, bit for bit).

Usage::

    .venv/bin/python benchmarks/bench_dataset_format.py
    .venv/bin/python benchmarks/bench_dataset_format.py --data /work/data/cli200 DIR2 ...
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from autocomplete3d.dataset.io import (
    Dataset,
    MotionWriter,
    compact_dataset,
    export_dataset,
    init_dataset,
    load_dataset,
)


def _size_mb(root: Path) -> float:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 1e6


def _best(fn, repeats: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _write_parquet(ds: Dataset, out: Path) -> Path:
    """The generator's way: a MotionWriter per motion, then one compaction."""
    init_dataset(out, **{k: v for k, v in ds.manifest.items() if k != "schema_version"})
    for m in ds:
        with MotionWriter(out, m.id, m.shape, source=m.source, pilot_id=m.pilot_id,
                          sample_rate_hz=m.sample_rate_hz, truth=m.truth) as w:
            w.write_flight(m.t, m.velocity, m.position, m.orbit_angle)
    return compact_dataset(out)


def _same_doubles(a: Dataset, b: Dataset) -> bool:
    if [m.id for m in a] != [m.id for m in b]:
        return False
    for x, y in zip(a, b, strict=True):
        for name in ("t", "velocity", "position"):
            if getattr(x, name).tobytes() != getattr(y, name).tobytes():
                return False
        if (x.orbit_angle is None) != (y.orbit_angle is None):
            return False
        if x.orbit_angle is not None and not np.array_equal(x.orbit_angle, y.orbit_angle,
                                                            equal_nan=True):
            return False
    return True


def measure(src: Path, work: Path, repeats: int) -> list[tuple]:
    ds = load_dataset(src)
    csv_dir, pq_dir = work / f"{src.name}-csv", work / f"{src.name}-parquet"
    for d in (csv_dir, pq_dir):
        shutil.rmtree(d, ignore_errors=True)
    w_csv = time.perf_counter()
    export_dataset(ds, csv_dir, "csv")
    w_csv = time.perf_counter() - w_csv
    w_pq = time.perf_counter()
    _write_parquet(ds, pq_dir)
    w_pq = time.perf_counter() - w_pq
    l_csv, a = _best(lambda: load_dataset(csv_dir), repeats)
    l_pq, b = _best(lambda: load_dataset(pq_dir), repeats)
    same = _same_doubles(a, b) and _same_doubles(ds, b)
    rows = sum(len(m) for m in ds)
    name = f"{src.name} ({len(ds)} motions, {rows} rows)"
    return [(name, "csv (v1)", _size_mb(csv_dir), l_csv, w_csv, same),
            (name, "parquet (v2)", _size_mb(pq_dir), l_pq, w_pq, same)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", nargs="*", default=None, metavar="DIR",
                    help="dataset directories (default: generate --n 200 --seed 2)")
    ap.add_argument("--work", default=None, help="scratch directory (default: a temporary one)")
    ap.add_argument("--repeats", type=int, default=3, help="loads per layout (best is kept)")
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="bench_dataset_format-"))
    work.mkdir(parents=True, exist_ok=True)
    data = [Path(d) for d in args.data] if args.data else []
    if not data:
        from autocomplete3d.dataset.generate import generate_dataset

        gen = work / "n200-seed2"
        if not (gen / "manifest.json").exists():
            print("generating: dataset generate --n 200 --seed 2 ...", flush=True)
            generate_dataset(200, seed=2, out=gen, progress=False)
        data = [gen]
    rows = []
    for src in data:
        print(f"measuring {src} ...", flush=True)
        rows += measure(src, work, args.repeats)
    print()
    print("| dataset | layout | MB on disk | load_dataset s | write s | same doubles |")
    print("|---|---|---:|---:|---:|---|")
    for name, layout, mb, load_s, write_s, same in rows:
        print(f"| {name} | {layout} | {mb:.1f} | {load_s:.2f} | {write_s:.2f} | "
              f"{'yes' if same else 'NO'} |")
    print(f"\nscratch: {work}")


if __name__ == "__main__":
    main()
