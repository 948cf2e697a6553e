"""Pilot-disjoint train / validation / test splits of a dataset's motions."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable

import numpy as np

from autocomplete3d.dataset.motion import Dataset, Motion
from autocomplete3d.types import SHAPES

__all__ = ["split_by_pilot"]


def split_by_pilot(
    data: Dataset | Iterable[Motion],
    fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
    seed: int = 0,
) -> tuple[tuple[Motion, ...], tuple[Motion, ...], tuple[Motion, ...]]:
    """Split motions into (train, val, test) with no pilot in two splits.

    Pilots are assigned greedily (largest first, ties in a seeded random order) to the split
    whose per-class counts fall furthest short of ``fractions``, so the classes are
    stratified as far as whole pilots allow. Motions keep their input order in each split.
    """
    motions = tuple(data.motions if isinstance(data, Dataset) else data)
    fr = np.asarray(fractions, dtype=float)
    if fr.shape != (3,) or np.any(~np.isfinite(fr)) or np.any(fr < 0.0) or abs(
        fr.sum() - 1.0
    ) > 1e-6:
        raise ValueError(f"fractions must be 3 non-negative numbers summing to 1, "
                         f"got {fractions!r}")
    by_pilot: dict[str, list[int]] = defaultdict(list)
    for i, m in enumerate(motions):
        by_pilot[m.pilot_id].append(i)
    wanted = int(np.count_nonzero(fr))
    if len(by_pilot) < wanted:
        raise ValueError(f"need at least {wanted} pilots for {wanted} non-empty splits, "
                         f"got {len(by_pilot)}")
    classes = {s: k for k, s in enumerate(SHAPES)}
    counts = {p: np.bincount([classes[motions[i].shape] for i in idx], minlength=3)
              for p, idx in by_pilot.items()}
    total = sum(counts.values())
    target = fr[:, None] * total[None, :]
    rng = np.random.default_rng(seed)
    pilots = sorted(by_pilot)
    order = rng.permutation(len(pilots))
    pilots = [pilots[k] for k in order]
    pilots.sort(key=lambda p: -int(counts[p].sum()))  # stable: ties keep the seeded order
    have = np.zeros((3, 3))
    assign: dict[str, int] = {}
    empty = [s for s in range(3) if fr[s] > 0]
    for p in pilots:
        c = counts[p]
        # Give every non-empty split a pilot while pilots remain for the others.
        remaining = len(pilots) - len(assign)
        need = [s for s in empty if have[s].sum() == 0]
        if need and remaining <= len(need):
            s_best = need[0]
        else:
            cost = []
            for s in range(3):
                if fr[s] == 0:
                    cost.append(math.inf)
                    continue
                trial = have.copy()
                trial[s] += c
                cost.append(float((((trial - target) / np.maximum(target, 1.0)) ** 2).sum()))
            s_best = int(np.argmin(cost))
        assign[p] = s_best
        have[s_best] += c
    out: tuple[list[Motion], list[Motion], list[Motion]] = ([], [], [])
    for m in motions:
        out[assign[m.pilot_id]].append(m)
    return tuple(out[0]), tuple(out[1]), tuple(out[2])
