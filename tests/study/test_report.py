"""Analysis of hand-made flight records: the summary.json contract, pairing, calibration,
targets, CSV round trip and the markdown tables."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats as sps

from autocomplete3d.study.report import (
    THESIS,
    analyse,
    read_trials_csv,
    render_markdown,
    write_trials_csv,
)
from autocomplete3d.study.trials import FlightRecord


def _records(n_pairs=9, seed=0):
    rng = np.random.default_rng(seed)
    shapes = ("cylinder", "cone", "box")
    out = []
    for k in range(n_pairs):
        shape = shapes[k % 3]
        tm, dm = rng.normal(38.0, 3.0), rng.normal(29.0, 2.0)
        common = dict(pilot_id=f"S{k // 3 + 1:02d}", skill="novice", trial=k % 3 + 1,
                      shape=shape, intended_length_m=28.0, intended_turning_rad=6.3)
        man = FlightRecord(condition="manual", position=1 + k % 2, time_s=tm, distance_m=dm,
                           smoothness_rad=10.0 + k, min_clearance_m=1.0, collisions=k % 2,
                           completed=True, **common)
        ass = FlightRecord(condition="assisted", position=2 - k % 2, time_s=0.6 * tm,
                           distance_m=0.65 * dm, smoothness_rad=7.0 + k, min_clearance_m=1.2,
                           collisions=0, completed=True, suggested=shape if k else "box",
                           suggestion_right=bool(k) or shape == "box", accepted=True,
                           accept_time_s=10.0, hand_fraction=0.4, **common)
        out += [man, ass]
    return out


def test_summary_contract_and_values():
    recs = _records()
    s = analyse(recs)
    json.dumps(s, allow_nan=False)  # JSON-safe
    assert s["trials"] == 18 and s["pairs"] == 9
    for metric in ("time_s", "distance_m", "smoothness_rad"):
        m = s["metrics"][metric]
        assert set(m) >= {"manual_mean", "assisted_mean", "reduction", "p_value"}
        man = [getattr(r, metric) for r in recs if r.condition == "manual"]
        ass = [getattr(r, metric) for r in recs if r.condition == "assisted"]
        assert m["manual_mean"] == pytest.approx(np.mean(man))
        assert m["reduction"] == pytest.approx(1 - np.mean(ass) / np.mean(man))
        assert m["p_value"] == pytest.approx(sps.ttest_rel(man, ass).pvalue)
    assert s["metrics"]["time_s"]["reduction"] == pytest.approx(0.4)
    assert s["collisions"] == {"manual": 4, "assisted": 0}
    assert s["suggestion_accuracy"] == pytest.approx(8 / 9)  # the first pair's is wrong
    assert s["per_shape"]["cone"]["time_s"]["n"] == 3
    # excess turning: the same paired differences, so the same p, a larger reduction
    ex = s["metrics"]["excess_turning_rad"]
    assert ex["p_value"] == pytest.approx(s["metrics"]["smoothness_rad"]["p_value"])
    assert ex["reduction"] > s["metrics"]["smoothness_rad"]["reduction"]
    # yardstick: flying exactly the intended orbit (28 m, 6.3 rad) against the manual means
    ideal = s["ideal_orbit"]
    assert ideal["distance_m"]["reduction"] == pytest.approx(
        1 - 28.0 / s["metrics"]["distance_m"]["manual_mean"])
    assert ideal["smoothness_rad"]["reduction"] == pytest.approx(1 - 6.3 / 14.0)


def test_targets_and_calibration():
    s = analyse(_records(n_pairs=30))
    t = s["targets"]
    assert t["time_s"]["met"] and t["distance_m"]["met"]
    assert not t["smoothness_rad"]["met"]  # 10+k -> 7+k is far from -50 %
    assert t["collisions"]["met"]
    c = s["calibration"]["cylinder"]["time_s"]
    assert c["thesis"] == THESIS["cylinder"]["time_s"]["manual"]
    assert c["ratio"] == pytest.approx(c["simulated"] / c["thesis"]) and c["within_tolerance"]


def test_incomplete_trials_are_left_out_of_the_pairs():
    recs = _records(n_pairs=4)
    recs[1] = FlightRecord(**{**recs[1].__dict__, "completed": False})
    s = analyse(recs)
    assert s["pairs"] == 3 and s["incomplete"] == {"manual": 0, "assisted": 1}


def test_csv_round_trip(tmp_path):
    recs = _records(n_pairs=3)
    back = read_trials_csv(write_trials_csv(tmp_path / "trials.csv", recs))
    for a, b in zip(recs, back, strict=True):
        for name in FlightRecord.columns():
            va, vb = getattr(a, name), getattr(b, name)
            assert vb == (pytest.approx(va, rel=1e-6) if isinstance(va, float) else va)


def test_markdown_has_the_thesis_tables_side_by_side():
    md = render_markdown(analyse(_records()), ["bars.png"])
    assert "SIMULATED pilots" in md
    assert "Table 4.2" in md and "Table 4.4" in md and "Calibration" in md
    assert "*39.12*" in md and "9.46e-06" in md  # thesis figures next to ours
    assert "![bars.png](bars.png)" in md


def test_markdown_says_how_early_the_hand_over_must_come():
    recs = [r.__class__(**{**r.__dict__, "intended_length_m": r.distance_m / 2.0})
            if r.condition == "manual" else r for r in _records()]
    s = analyse(recs)
    w = s["ideal_orbit"]["distance_m"]["manual_over_orbit"]
    assert w == pytest.approx(
        np.mean([r.distance_m for r in recs if r.condition == "manual"])
        / np.mean([r.intended_length_m for r in recs if r.condition == "manual"]))
    need = (w * 0.7 - 1.0) / (w - 1.0)  # f w + (1 - f) = 0.7 w
    md = render_markdown(s, [])
    assert f"before {100 * need:.0f} % of the revolution" in md
    assert f"{w:.2f} times their intended revolution" in md


def test_completions_are_compared_with_the_pilots_own_flying_over_the_same_spans():
    import dataclasses

    recs = _records()
    auto = [0.05, 0.10, 0.20, 0.30, 0.08, 0.12, 0.40, 0.02, 0.15]
    pilot = [0.10, 0.20, 0.10, 0.35, 0.09, 0.30, 0.20, 0.04, None]
    k = 0
    for i, r in enumerate(recs):
        if r.condition == "assisted":
            recs[i] = dataclasses.replace(r, completion_error=auto[k], pilot_span_error=pilot[k])
            k += 1
    vp = analyse(recs)["completion_vs_pilot"]
    a, p = np.array(auto[:8]), np.array(pilot[:8])  # the last has no yardstick
    assert vp["n"] == 8 and vp["autopilot_closer"] == int(np.sum(a < p)) == 6
    assert vp["median_difference"] == pytest.approx(np.median(a - p))
    assert vp["wilcoxon_p"] == pytest.approx(sps.wilcoxon(a - p).pvalue)
    assert vp["pilot"]["median"] == pytest.approx(np.median(p))
    assert "closer in 6 of 8" in render_markdown(analyse(recs))
