"""Analysis of a study: the flight records' ``trials.csv``, and :func:`analyse`, which turns
the records into the ``summary.json`` dict (paired tests with effect sizes per shape and
overall, the calibration of the manual condition against the thesis, collisions, suggestion
accuracy, the completions against the pilots, NASA-TLX for human studies). Rendering the
summary (markdown, figures) is :mod:`autocomplete3d.study.report`'s, which re-exports every
public name here.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.study.stats import compare, wilcoxon
from autocomplete3d.study.trials import FlightRecord

#: The metrics compared: record field -> (label, unit).
METRICS: dict[str, tuple[str, str]] = {
    "time_s": ("Time", "s"),
    "distance_m": ("Distance", "m"),
    "smoothness_rad": ("Total turning", "rad"),
}
#: The same metrics of the orbit part of a flight with an approach: metric -> record field.
ORBIT_METRICS: dict[str, str] = {"time_s": "orbit_time_s", "distance_m": "orbit_distance_m",
                                 "smoothness_rad": "orbit_smoothness_rad"}
SHAPE_NAMES: tuple[str, ...] = ("cylinder", "cone", "box")

#: The thesis's human figures (Table 4.2 means, Table 4.4 p-values), 14 participants.
THESIS: dict[str, dict[str, dict[str, float]]] = {
    "cylinder": {"time_s": {"manual": 39.12, "assisted": 25.12, "p": 9.46e-6},
                 "distance_m": {"manual": 29.624, "assisted": 20.73, "p": 0.000103},
                 "smoothness_rad": {"manual": 6450.493, "assisted": 3134.975, "p": 0.00135}},
    "cone": {"time_s": {"manual": 36.6, "assisted": 23.86, "p": 2.07e-5},
             "distance_m": {"manual": 30.618, "assisted": 20.603, "p": 0.00315},
             "smoothness_rad": {"manual": 5010.52, "assisted": 2919.78, "p": 0.001519}},
    "box": {"time_s": {"manual": 36.68, "assisted": 22.5, "p": 0.000185},
            "distance_m": {"manual": 27.45383, "assisted": 16.5568, "p": 0.001127},
            "smoothness_rad": {"manual": 6137.663, "assisted": 3125.872, "p": 0.005045}},
}
#: The issue's targets for the assisted condition: least reduction per metric, largest p.
TARGETS: dict[str, float] = {"time_s": 0.30, "distance_m": 0.30, "smoothness_rad": 0.50,
                             "p_value": 0.005}
#: Calibration tolerance of the manual condition against the thesis's manual means.
CALIBRATION_TOLERANCE = 0.25


# ------------------------------------------------------------------------------ CSV
def write_trials_csv(path: str | Path, records: Iterable[FlightRecord]) -> Path:
    """Write one row per flight record to ``path`` (the approach columns only if a record
    has an approach)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    records = list(records)
    names = FlightRecord.columns(approach=any(r.approach is not None for r in records))
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        for r in records:
            row = r.to_row()
            w.writerow({k: row[k] for k in names})
    return path


def read_trials_csv(path: str | Path) -> list[FlightRecord]:
    """Records from a ``trials.csv``; a bad row raises ``ValueError`` naming its line."""
    out = []
    with Path(path).open(newline="") as fh:
        for line, row in enumerate(csv.DictReader(fh), start=2):
            try:
                out.append(FlightRecord.from_row(row))
            except ValueError as exc:
                raise ValueError(f"{path}:{line}: {exc}") from None
    return out


# ------------------------------------------------------------------------- analysis
def _pairs(records: Sequence[FlightRecord]) -> list[tuple[FlightRecord, FlightRecord]]:
    """(manual, assisted) pairs of the same trial where both conditions were completed."""
    by_key: dict[str, dict[str, FlightRecord]] = {}
    for r in records:
        by_key.setdefault(r.key, {})[r.condition] = r
    out = []
    for k in by_key:
        both = by_key[k]
        if "manual" in both and "assisted" in both and both["manual"].completed \
                and both["assisted"].completed:
            out.append((both["manual"], both["assisted"]))
    return out


def _excess(r: FlightRecord) -> float:
    return r.smoothness_rad - (r.intended_turning_rad or 0.0)


def _group(pairs) -> dict[str, Any]:
    out = {}
    for metric in METRICS:
        out[metric] = compare([getattr(m, metric) for m, _ in pairs],
                              [getattr(a, metric) for _, a in pairs]).to_dict()
    if pairs and all(m.intended_turning_rad is not None for m, _ in pairs):
        out["excess_turning_rad"] = compare([_excess(m) for m, _ in pairs],
                                            [_excess(a) for _, a in pairs]).to_dict()
    return out


def _mean(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def analyse(records: Sequence[FlightRecord], tlx: Sequence[Mapping] | None = None,
            meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``summary.json`` dict of ``records`` (and of TLX rows ``{pilot_id, trial,
    condition, raw, weighted, ratings}`` for human studies).

    Pairs are the trials completed in both conditions; ``reduction`` is
    ``1 - assisted_mean / manual_mean``; ``p_value`` is the paired t-test's.
    """
    records = list(records)
    pairs = _pairs(records)
    assisted = [r for r in records if r.condition == "assisted"]
    offered = [r for r in assisted if r.suggested is not None]
    right = [r for r in offered if r.suggestion_right]
    per_shape = {s: _group([p for p in pairs if p[0].shape == s]) for s in SHAPE_NAMES}
    calib = {}
    for s in SHAPE_NAMES:
        ms = [m for m, _ in pairs if m.shape == s]
        row: dict[str, Any] = {"n": len(ms), "intended_length_m": _mean(
            m.intended_length_m for m in ms), "size_m": _mean(m.size_m for m in ms)}
        for metric in ("time_s", "distance_m"):
            sim = _mean(_orbit_value(m, metric) for m in ms)  # approach left out
            th = THESIS[s][metric]["manual"]
            ratio = None if sim is None else sim / th
            row[metric] = {"simulated": sim, "thesis": th, "ratio": ratio,
                           "within_tolerance": None if ratio is None
                           else abs(ratio - 1.0) <= CALIBRATION_TOLERANCE}
        calib[s] = row
    skills = sorted({m.skill for m, _ in pairs})
    per_skill = {k: {"n": sum(m.skill == k for m, _ in pairs),
                     **{metric: {"manual_mean": _mean(getattr(m, metric) for m, _ in pairs
                                                      if m.skill == k),
                                 "assisted_mean": _mean(getattr(a, metric) for m, a in pairs
                                                        if m.skill == k)}
                        for metric in METRICS}} for k in skills}
    summary: dict[str, Any] = {
        "kind": (meta or {}).get("kind", "simulated"),
        "trials": len(records),
        "pairs": len(pairs),
        "pilots": len({r.pilot_id for r in records}),
        "metrics": _group(pairs),
        "per_shape": per_shape,
        "collisions": {c: int(sum(r.collisions for r in records if r.condition == c))
                       for c in ("manual", "assisted")},
        "incomplete": {c: int(sum(not r.completed for r in records if r.condition == c))
                       for c in ("manual", "assisted")},
        "suggestion_accuracy": len(right) / len(offered) if offered else None,
        "suggestions": {
            "assisted_trials": len(assisted), "offered": len(offered), "right": len(right),
            "accepted": int(sum(bool(r.accepted) for r in assisted)),
            "mean_hand_fraction": _mean(r.hand_fraction for r in assisted if r.accepted),
            "mean_accept_time_s": _mean(r.accept_time_s for r in assisted if r.accepted),
        },
        "completion_error": _spread(r.completion_error for r in assisted),
        "completion_vs_pilot": _against_pilot(assisted),
        "order": {f"{c}_first": int(sum(r.position == 1 for r in records if r.condition == c))
                  for c in ("manual", "assisted")},
        "calibration": calib,
        "per_skill": per_skill,
        "thesis": THESIS,
        "targets": _targets(_group(pairs), records),
        "ideal_orbit": _ideal(pairs),
        "meta": dict(meta or {}),
    }
    if any(r.approach is not None for r in records):
        summary["approach"] = _approach_summary(records, pairs)
    if tlx:
        summary["tlx"] = _tlx_summary(tlx)
    return summary


def _orbit_value(r: FlightRecord, metric: str) -> float:
    """``metric`` of the orbit part of ``r`` (the whole flight's when it had no approach)."""
    v = getattr(r, ORBIT_METRICS[metric])
    return getattr(r, metric) if v is None else v


def _approach_summary(records: Sequence[FlightRecord], pairs) -> dict[str, Any]:
    """The approaches flown and the paired comparisons of the orbit part of every flight
    (from where the pilot began the orbit, or the autopilot took over if that came first),
    beside those of the whole flights."""
    kinds: dict[str, int] = {}
    for r in records:
        if r.condition == "manual" and r.approach is not None:
            kinds[r.approach] = kinds.get(r.approach, 0) + 1

    def group(ps) -> dict[str, Any]:
        return {metric: compare([_orbit_value(m, metric) for m, _ in ps],
                                [_orbit_value(a, metric) for _, a in ps]).to_dict()
                for metric in METRICS}

    with_ap = [(m, a) for m, a in pairs if m.approach is not None]

    def by_kind(kind: str) -> dict[str, Any]:
        ps = [(m, a) for m, a in pairs if m.approach == kind]
        return {"pairs": len(ps), "accepted": int(sum(bool(a.accepted) for _, a in ps)),
                "whole": _group(ps), "orbit": group(ps)}

    return {
        "trials": int(sum(r.condition == "manual" for r in records)),
        "with_approach": int(sum(kinds.values())), "kinds": dict(sorted(kinds.items())),
        # (turning is resampled by arc length from each part's first sample, so the parts'
        # turning need not add up to the whole's)
        "approach_part": {metric: _mean(getattr(m, metric) - _orbit_value(m, metric)
                                        for m, _ in with_ap)
                          for metric in ("time_s", "distance_m")},
        "orbit_metrics": group(pairs),
        "orbit_per_shape": {s: group([p for p in pairs if p[0].shape == s])
                            for s in SHAPE_NAMES},
        "per_kind": {k: by_kind(k) for k in sorted(kinds)},
    }


def _targets(overall: Mapping[str, Any], records) -> dict[str, Any]:
    out = {}
    for metric in METRICS:
        c = overall[metric]
        red, p = c["reduction"], c["p_value"]
        out[metric] = {"reduction": red, "needed": TARGETS[metric], "p_value": p,
                       "met": bool(red is not None and p is not None and red >= TARGETS[metric]
                                   and p < TARGETS["p_value"])}
    col = {c: sum(r.collisions for r in records if r.condition == c)
           for c in ("manual", "assisted")}
    out["collisions"] = {"manual": col["manual"], "assisted": col["assisted"],
                         "met": col["assisted"] <= col["manual"]}
    return out


def _ideal(pairs) -> dict[str, Any]:
    """What flying exactly the intended orbit would give against the manual means: a yardstick
    of how much any assistant could save with these pilots and shapes (not a strict bound: a
    pilot who cuts inside the orbit flies less). A flight with an approach counts its orbit
    part: no assistant shortens the approach."""
    if not pairs or any(m.intended_length_m is None or m.intended_turning_rad is None
                        for m, _ in pairs):
        return {}
    length = float(np.mean([m.intended_length_m for m, _ in pairs]))
    turning = float(np.mean([m.intended_turning_rad for m, _ in pairs]))
    dist = float(np.mean([_orbit_value(m, "distance_m") for m, _ in pairs]))
    turn = float(np.mean([_orbit_value(m, "smoothness_rad") for m, _ in pairs]))
    return {"distance_m": {"orbit_mean": length, "reduction": 1.0 - length / dist,
                           "manual_over_orbit": dist / length},
            "smoothness_rad": {"orbit_mean": turning, "reduction": 1.0 - turning / turn}}


def _tlx_summary(rows: Sequence[Mapping]) -> dict[str, Any]:
    from autocomplete3d.study.tlx import SUBSCALES

    by: dict[tuple, dict[str, Mapping]] = {}
    for r in rows:
        by.setdefault((r["pilot_id"], int(r["trial"])), {})[r["condition"]] = r
    pairs = [(v["manual"], v["assisted"]) for v in by.values()
             if "manual" in v and "assisted" in v]
    out: dict[str, Any] = {"forms": len(rows), "pairs": len(pairs)}
    out["raw"] = compare([m["raw"] for m, _ in pairs], [a["raw"] for _, a in pairs]).to_dict()
    wp = [(m, a) for m, a in pairs if m.get("weighted") is not None
          and a.get("weighted") is not None]
    if wp:
        out["weighted"] = compare([m["weighted"] for m, _ in wp],
                                  [a["weighted"] for _, a in wp]).to_dict()
    out["subscales"] = {k: compare([m["ratings"][k] for m, _ in pairs],
                                   [a["ratings"][k] for _, a in pairs]).to_dict()
                        for k in SUBSCALES}
    return out


def _against_pilot(assisted) -> dict[str, Any]:
    """The completions as flown against the pilots' own manual flights over the same orbit
    spans (``pilot_span_error``, same pairs): spreads of both, and the paired Wilcoxon test."""
    pairs = [(r.completion_error, r.pilot_span_error) for r in assisted
             if r.completion_error is not None and r.pilot_span_error is not None]
    out: dict[str, Any] = {"n": len(pairs), "pilot": _spread(p for _, p in pairs)}
    if len(pairs) >= 2:
        auto, pilot = (np.array(x, dtype=float) for x in zip(*pairs, strict=True))
        w = wilcoxon(auto, pilot)
        out.update(autopilot_closer=int(np.sum(auto < pilot)),
                   median_difference=float(np.median(auto - pilot)),
                   wilcoxon_p=None if math.isnan(w.p_value) else w.p_value)
    return out


def _spread(values) -> dict[str, Any]:
    """``n``, median, 90th percentile and count above 0.25 of the values that are not None."""
    v = np.array([x for x in values if x is not None], dtype=float)
    if not len(v):
        return {"n": 0, "median": None, "p90": None, "above_0.25": 0}
    return {"n": int(len(v)), "median": float(np.median(v)), "p90": float(np.percentile(v, 90)),
            "above_0.25": int(np.sum(v > 0.25))}
