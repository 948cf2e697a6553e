"""Named training configurations, trained side by side on one dataset by one command.

    python -m autocomplete3d.training.candidates --data DIR --out DIR [--only NAME ...]

trains each candidate of :data:`CANDIDATES` with :func:`~autocomplete3d.training.train.train`
into ``OUT/NAME`` (model, metrics.json, plots; all on the same seeded pilot split), skips
a candidate whose model is already there, and prints its held-out metrics. Evaluate them
side by side with ``benchmarks/bench_classifier.py --data DIR --candidates OUT``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from autocomplete3d.training.prepare import PrefixConfig
from autocomplete3d.training.train import TrainConfig, train

#: Early-decision prefixes: more random cuts, from a quarter orbit on.
EARLY_PREFIXES = PrefixConfig(n_random=4, min_orbit_rad=math.radians(90.0))

CANDIDATES: dict[str, Callable[[], TrainConfig]] = {
    "geometric": lambda: TrainConfig(channels="geometric"),
    "thesis": TrainConfig.thesis,
    "axis": lambda: TrainConfig(channels="axis"),
    "axis-early": lambda: TrainConfig(channels="axis", prefixes=EARLY_PREFIXES),
    "axis-smooth": lambda: TrainConfig(channels="axis", smoothing=25),
    # Straight approaches before a fifth of the examples: a model trained on orbits flown from
    # their first sample takes a straight flight into a circle for a shrinking radius (a cone).
    "axis-lead-in": lambda: TrainConfig(channels="axis", lead_in=0.2),
}


def train_candidates(
    data_dir: str | Path,
    out_dir: str | Path,
    names=None,
    progress: bool = True,
    overrides: dict | None = None,
) -> dict[str, Path]:
    """Train the named candidates (all by default) into ``out_dir/NAME``; skip done ones.

    ``overrides`` replaces settings of every candidate (e.g. a small network for a test).
    """
    names = list(names or CANDIDATES)
    bad = [n for n in names if n not in CANDIDATES]
    if bad:
        raise ValueError(f"unknown candidates {bad}; expected some of {', '.join(CANDIDATES)}")
    out: dict[str, Path] = {}
    for name in names:
        model_dir = Path(out_dir) / name
        if not (model_dir / "metrics.json").is_file():
            cfg = replace(CANDIDATES[name](), progress=progress, **(overrides or {}))
            train(data_dir, model_dir, cfg)
        out[name] = model_dir
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, type=Path, help="dataset directory")
    p.add_argument("--out", required=True, type=Path, help="directory of the candidate models")
    p.add_argument("--only", nargs="*", default=None, help=f"some of {', '.join(CANDIDATES)}")
    args = p.parse_args(argv)
    try:
        dirs = train_candidates(args.data, args.out, args.only)
    except ValueError as e:
        print(f"error: {e}")
        return 1
    for name, d in dirs.items():
        m = json.loads((d / "metrics.json").read_text())
        second = {
            k: round(v["second_changepoint"]["accuracy"], 3)
            for k, v in m["changepoint_prefixes"].items()
        }
        print(f"{name:<12} whole {m['accuracy']:.3f}  2nd change point {second}  ({d})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
