"""Report of a study: tables like the thesis's Tables 4.2 and 4.4, the calibration,
targets and NASA-TLX tables in ``report.md``, and PNG figures, rendered from the summary that
:func:`analyse` (:mod:`autocomplete3d.study.analysis`, whose public names are importable from
here too) makes of the flight records.

:func:`write_report` writes ``trials.csv``, ``summary.json``, ``report.md``, ``bars.png`` and
``trajectories.png``. The same code serves simulated and human studies.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.study.analysis import (
    CALIBRATION_TOLERANCE,
    METRICS,
    ORBIT_METRICS,
    SHAPE_NAMES,
    TARGETS,
    THESIS,
    analyse,
    read_trials_csv,
    write_trials_csv,
)
from autocomplete3d.study.trials import FlightPath, FlightRecord

__all__ = ["METRICS", "ORBIT_METRICS", "SHAPE_NAMES", "THESIS", "TARGETS", "analyse", "write_trials_csv",
           "read_trials_csv", "write_report", "render_markdown", "plot_bars",
           "plot_trajectories"]


# ------------------------------------------------------------------------- markdown
def _f(v: Any, fmt: str = ".2f") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, fmt)


def _p(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.3g}" if v >= 1e-4 else f"{v:.2e}"


def _pct(v: Any) -> str:
    return "-" if v is None else f"{100.0 * v:+.1f} %"


def render_markdown(summary: Mapping[str, Any], figures: Sequence[str] = ()) -> str:
    """The ``report.md`` text of ``summary`` (from :func:`analyse`)."""
    meta = summary.get("meta", {})
    config = meta.get("config") or {}
    human = summary.get("kind") == "human"
    L: list[str] = []
    who = "human participants" if human else "SIMULATED pilots (not people)"
    L += [f"# 3D Autocomplete study: {who}", ""]
    if not human:
        style = config.get("pilot_style")
        how = {
            "intermittent": "*intermittent* pilots: like people tracking a moving target, "
                            "they re-aim their correction in discrete moves every 0.45-1 s, "
                            "from a position judged with an error of 0.25-0.6 m (depth is "
                            "hard to see in a first-person view), so their path weaves round "
                            "the intended orbit; they pause now and then and fly a little "
                            "past the end to be sure the shape is covered",
            "steady": "*steady* pilots: continuous corrections, near-ideal paths",
        }.get(style)
        L += ["Every figure below comes from simulated pilots (`autocomplete3d.sim.pilots`: "
              "human-like joystick models with delay, tremor, dead-zone, wandering standoff"
              + (f"; here {how}" if how else "") + ") flying a simulated quadrotor. They "
              "are set side by side with the thesis's human results (Tables 4.2 and 4.4), "
              "which they do not replace.", ""]
    if meta.get("command"):
        L += ["Made with:", "", "```", str(meta["command"]), "```", ""]
    facts = [f"{summary['pilots']} pilots", f"{summary['trials']} flights",
             f"{summary['pairs']} complete pairs"]
    for k in ("seed", "model", "backend", "workers", "elapsed_s", "trial_cpu_s"):
        if k in meta and meta[k] is not None:
            facts.append(f"{k} {meta[k]}")
    L += ["; ".join(facts) + ".", ""]
    ap = summary.get("approach")
    if ap:
        kinds = ", ".join(f"{k} {n}" for k, n in ap["kinds"].items())
        L += [f"**Approach share {config.get('approach_share', 0):g}**: {ap['with_approach']} "
              f"of {ap['trials']} trials start away from the orbit ({kinds}) and fly to it "
              "first, the same approach in both conditions; the assistant is on from the "
              "first sample.", ""]
    L += _method_lines()
    if ap:
        L[-1:] = ["- With an approach (take-off, hover, transit to the object), time, distance "
                  "and turning still cover the whole flight from its first sample, approach "
                  "included; the same metrics of the **orbit part** alone (from the sample "
                  "where the pilot began the orbit, or where the autopilot took over if that "
                  "came first) are set beside them in their own table, since the approach "
                  "is the same in both conditions and dilutes every reduction of the whole "
                  "flight. Hand fraction and the pilots' yardstick over the autopilot's span "
                  "count the orbit part only.", ""]
    noise = config.get("common_noise")
    if not human and noise is not None:
        L[-1:] = ["- Both conditions of a trial fly with the same flight seed (common random "
                  "numbers): the pilot's tremor, misjudgements and gusts are the same, so the "
                  "flights are identical until the assistant steps in and the difference is "
                  "the assistant's." if noise else "- Each condition of a trial flies with "
                  "its own flight seed (`--independent-noise`): differences include chance.",
                  ""]
    rounds = config.get("round_offers")
    if not human and rounds is not None:
        L[-1:] = ["- Round-orbit offers " + (
            "on: while the recogniser cannot tell a cylinder from a cone, the better of the "
            "two fits is offered under its label." if rounds else
            "off (`--no-round-offers`): only a label the recogniser committed to is offered."),
            ""]
    axis = config.get("scene_axis")
    centre = config.get("scene_centre_m") if axis else None
    if not human and axis is not None:
        L[-1:] = ["- " + (
            "The assistant fits about a free axis (`--no-scene-axis`): tilt prior on the "
            "vertical, as without a scene." if not axis else
            "The assistant fits about the circled object's axis, which the simulated scene "
            "knows (its tilt prior is centred there, not on the vertical); radius, centre, "
            "climb and phase come from the partial motion (`--no-scene-centre`)."
            if centre is None else
            "The assistant fits about the circled object's axis line, which the simulated "
            "scene knows: its tilt prior is centred on the object's axis, not on the vertical, "
            f"and the orbit's axis line held near the object's (prior sigma {centre:g} m on "
            "its offset); radius, climb and phase come from the partial motion."), ""]
    if not human and config.get("offer_unreliable"):
        L[-1:] = ["- Unreliable fits offered too (`--offer-unreliable`, an ablation): by "
                  "default a completion whose fit is flagged unreliable is not offered.", ""]
    L += _table42(summary) + _approach_lines(summary) + _table44(summary)
    L += _stats_tables(summary)
    L += _other_lines(summary)
    if not human:
        L += _calibration_lines(summary)
    L += _target_lines(summary)
    L += _tlx_lines(summary)
    if figures:
        L += ["## Figures", ""]
        for fig in figures:
            L += [f"![{fig}]({fig})", ""]
    return "\n".join(L) + "\n"


def _method_lines() -> list[str]:
    return [
        "## How each trial is measured", "",
        "- **time** (s): from the first sample of the flight to the sample where the shape "
        "has been covered (one full revolution; when assisted, once the autopilot has "
        "finished and handed back).",
        "- **distance** (m): length of the flown polyline over the same span.",
        "- **total turning** (rad), the smoothness: the path is resampled every 0.25 m of "
        "arc length and the angles between consecutive displacement vectors, "
        "`atan2(|d_j x d_j+1|, d_j . d_j+1)`, are summed (`autocomplete3d.metrics."
        "smoothness_rad`). It is the thesis's quantity (the sum of the absolute direction "
        "changes along the path, in radians: lower is smoother) made independent of the "
        "sample rate and of hovering. The thesis summed at its sample rate, so its figures "
        "are thousands of radians of sample-to-sample noise; ours are not comparable in "
        "size, only in direction and relative change. One revolution of the intended orbit "
        "itself turns about 2 pi rad, a floor no flight can go below: the *excess turning* "
        "(total minus that of the intended orbit) is shown too.",
        "- **minimum clearance** (m): smallest gap between the airframe sphere and the shape.",
        "- A collision is counted and the condition flown again from the start (new seed), "
        "as the thesis restarted a trial; the metrics are those of the completed flight.",
        "- Tests are paired by trial (same pilot, same shape): paired t-test (Cohen's d_z) "
        "and Wilcoxon signed-rank (matched-pairs rank-biserial r), two-sided, on "
        "manual - assisted.", ""]


def _table42(s) -> list[str]:
    L = ["## Table 4.2 style: mean per trial", "",
         "| shape | n | time manual [s] | time auto [s] | distance manual [m] | "
         "distance auto [m] | turning manual [rad] | turning auto [rad] |",
         "|---|---|---|---|---|---|---|---|"]
    for shape in SHAPE_NAMES:
        g = s["per_shape"][shape]
        cells = []
        for metric in METRICS:
            cells += [_f(g[metric]["manual_mean"]), _f(g[metric]["assisted_mean"])]
        L.append(f"| {shape} | {g['time_s']['n']} | " + " | ".join(cells) + " |")
        th = THESIS[shape]
        cells = []
        for metric in METRICS:
            cells += [_f(th[metric]["manual"]), _f(th[metric]["assisted"])]
        L.append(f"| *{shape}, thesis* | *14 x 5* | " + " | ".join(f"*{c}*" for c in cells)
                 + " |")
    g = s["metrics"]
    cells = []
    for metric in METRICS:
        cells += [_f(g[metric]["manual_mean"]), _f(g[metric]["assisted_mean"])]
    L += [f"| **all** | {g['time_s']['n']} | " + " | ".join(cells) + " |", ""]
    return L


def _approach_lines(s) -> list[str]:
    ap = s.get("approach")
    if not ap:
        return []
    L = ["## Whole flight and orbit part", "",
         "Reductions (1 - assisted / manual mean, paired t-test p) of the whole flight, "
         "approach included, and of its orbit part alone; per shape, then per kind of "
         "approach (with the assisted flights whose completion was accepted).", "",
         "| group | n | time: whole | time: orbit part | distance: whole | distance: orbit "
         "part | turning: whole | turning: orbit part |", "|---|---|---|---|---|---|---|---|"]
    rows = [(shape, s["metrics"] if shape == "all" else s["per_shape"][shape],
             ap["orbit_metrics"] if shape == "all" else ap["orbit_per_shape"][shape])
            for shape in [*SHAPE_NAMES, "all"]]
    rows += [(f"after {kind} (accepted {g['accepted']})", g["whole"], g["orbit"])
             for kind, g in ap.get("per_kind", {}).items()]
    for name, whole, orbit in rows:
        cells = []
        for metric in METRICS:
            for g in (whole, orbit):
                c = g[metric]
                cells.append(f"{_pct(c['reduction'])} (p {_p(c['p_value'])})")
        L.append(f"| {name} | {whole['time_s']['n']} | " + " | ".join(cells) + " |")
    o = ap["orbit_metrics"]
    part = ap["approach_part"]
    L += ["", "Orbit part, means manual / assisted: time "
          f"{_f(o['time_s']['manual_mean'])} / {_f(o['time_s']['assisted_mean'])} s, distance "
          f"{_f(o['distance_m']['manual_mean'])} / {_f(o['distance_m']['assisted_mean'])} m, "
          f"turning {_f(o['smoothness_rad']['manual_mean'])} / "
          f"{_f(o['smoothness_rad']['assisted_mean'])} rad. The approach itself (manual "
          f"flights with one) took {_f(part['time_s'], '.1f')} s and "
          f"{_f(part['distance_m'], '.1f')} m on average.", ""]
    return L


def _table44(s) -> list[str]:
    L = ["## Table 4.4 style: p-values (paired t-test; Wilcoxon in brackets)", "",
         "| shape | distance | time | turning | thesis distance | thesis time | "
         "thesis turning |", "|---|---|---|---|---|---|---|"]
    for shape in [*SHAPE_NAMES, "all"]:
        g = s["metrics"] if shape == "all" else s["per_shape"][shape]
        cells = []
        for metric in ("distance_m", "time_s", "smoothness_rad"):
            w = g[metric].get("wilcoxon", {}).get("p_value")
            cells.append(f"{_p(g[metric]['p_value'])} ({_p(w)})")
        th = ["-"] * 3 if shape == "all" else [
            _p(THESIS[shape][m]["p"]) for m in ("distance_m", "time_s", "smoothness_rad")]
        L.append(f"| {shape} | " + " | ".join(cells + th) + " |")
    return L + [""]


def _stats_tables(s) -> list[str]:
    L = ["## Paired tests and effect sizes", "",
         "| group | metric | n | manual mean (sd) | assisted mean (sd) | reduction | t (df) | "
         "p | d_z | 95 % CI of diff | W+ / W- | p (Wilcoxon) | r (rank-biserial) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    metrics = [*METRICS, "excess_turning_rad"]
    for shape in [*SHAPE_NAMES, "all"]:
        g = s["metrics"] if shape == "all" else s["per_shape"][shape]
        for metric in metrics:
            c = g.get(metric)
            if c is None or c["n"] == 0:
                continue
            t, w = c.get("t_test") or {}, c.get("wilcoxon") or {}
            ci = t.get("ci95") or [None, None]
            L.append(
                f"| {shape} | {metric} | {c['n']} | {_f(c['manual_mean'])} "
                f"({_f(c['manual_sd'])}) | {_f(c['assisted_mean'])} ({_f(c['assisted_sd'])}) "
                f"| {_pct(c['reduction'])} | {_f(t.get('t'))} ({t.get('df', '-')}) | "
                f"{_p(t.get('p_value'))} | {_f(t.get('cohens_dz'))} | [{_f(ci[0])}, "
                f"{_f(ci[1])}] | {_f(w.get('w_plus'), '.1f')} / {_f(w.get('w_minus'), '.1f')} "
                f"| {_p(w.get('p_value'))} | {_f(w.get('rank_biserial'))} |")
    return L + [""]


def _other_lines(s) -> list[str]:
    sg = s["suggestions"]
    acc = s["suggestion_accuracy"]
    ce = s.get("completion_error") or {"n": 0}
    flown = ("- completions as flown (autopilot path against the intended orbit, symmetric "
             "mean distance over the orbit radius): none" if not ce["n"] else
             f"- completions as flown (autopilot path against the intended orbit, symmetric "
             f"mean distance over the orbit radius), {ce['n']} flights: median "
             f"{ce['median']:.3f}, 90th percentile {ce['p90']:.3f}, above 0.25 in "
             f"{ce['above_0.25']} ({100 * ce['above_0.25'] / ce['n']:.0f} %)")
    vp = s.get("completion_vs_pilot") or {"n": 0}
    if vp["n"] >= 2:
        flown += (f"; by hand over the same orbit spans (the manual flight of each trial) the "
                  f"pilots were {vp['pilot']['median']:.3f} / {vp['pilot']['p90']:.3f} "
                  f"(median / 90th percentile) from the intended orbit: the autopilot was "
                  f"closer in {vp['autopilot_closer']} of {vp['n']}, median difference "
                  f"{vp['median_difference']:+.3f} (paired Wilcoxon p "
                  f"{_p(vp['wilcoxon_p'])})")
    return [
        "## Collisions, completion and suggestions", "",
        f"- collisions (each restarted the flight): manual {s['collisions']['manual']}, "
        f"assisted {s['collisions']['assisted']}",
        f"- flights not completed (out of attempts or time): manual "
        f"{s['incomplete']['manual']}, assisted {s['incomplete']['assisted']}",
        f"- suggestions: offered in {sg['offered']} of {sg['assisted_trials']} assisted "
        f"flights; the first one right in {sg['right']} (accuracy "
        f"{_f(None if acc is None else 100 * acc, '.1f')} %); accepted in {sg['accepted']}; "
        f"at acceptance the pilot had flown {_f(None if sg['mean_hand_fraction'] is None else 100 * sg['mean_hand_fraction'], '.0f')} % "  # noqa: E501
        f"of the revolution by hand ({_f(sg['mean_accept_time_s'], '.1f')} s) on average. "
        "The thesis reports every motion predicted correctly.",
        flown,
        f"- order (counterbalanced): manual flown first in {s['order']['manual_first']} "
        f"trials, assisted first in {s['order']['assisted_first']}.", ""]


def _calibration_lines(s) -> list[str]:
    L = ["## Calibration of the manual condition against the thesis", "",
         f"The simulated manual means should lie within +-{100 * CALIBRATION_TOLERANCE:.0f} % "
         "of the thesis's manual means for shapes of comparable size (thesis manual flights "
         "were 27.5-30.6 m: one revolution a few metres off shapes a few metres across)"
         + ("; with an approach, the orbit part of each flight." if s.get("approach") else "."),
         "",
         "| shape | n | mean shape size [m] | intended revolution [m] | time sim / thesis [s] "
         "| ratio | distance sim / thesis [m] | ratio | within +-25 % |",
         "|---|---|---|---|---|---|---|---|---|"]
    for shape in SHAPE_NAMES:
        c = s["calibration"][shape]
        t, d = c["time_s"], c["distance_m"]
        ok = t["within_tolerance"] and d["within_tolerance"]
        L.append(f"| {shape} | {c['n']} | {_f(c['size_m'])} | {_f(c['intended_length_m'])} | "
                 f"{_f(t['simulated'])} / {_f(t['thesis'])} | {_f(t['ratio'])} | "
                 f"{_f(d['simulated'])} / {_f(d['thesis'])} | {_f(d['ratio'])} | "
                 f"{'yes' if ok else 'NO'} |")
    L += ["", "Per skill (manual / assisted means):", "",
          "| skill | pairs | time [s] | distance [m] | turning [rad] |", "|---|---|---|---|---|"]
    for k, v in s["per_skill"].items():
        cells = [f"{_f(v[m]['manual_mean'])} / {_f(v[m]['assisted_mean'])}" for m in METRICS]
        L.append(f"| {k} | {v['n']} | " + " | ".join(cells) + " |")
    return L + [""]


def _target_lines(s) -> list[str]:
    L = ["## Targets (assisted at least as good as the thesis)", "",
         "| target | needed | got | met |", "|---|---|---|---|"]
    for metric, (label, _) in METRICS.items():
        t = s["targets"][metric]
        L.append(f"| {label} reduction, p < {TARGETS['p_value']} | "
                 f">= {100 * t['needed']:.0f} % | {_pct(t['reduction'])}, p = {_p(t['p_value'])} "
                 f"| {'yes' if t['met'] else 'NO'} |")
    c = s["targets"]["collisions"]
    L.append(f"| collisions assisted <= manual | - | {c['assisted']} vs {c['manual']} | "
             f"{'yes' if c['met'] else 'NO'} |")
    ideal = s.get("ideal_orbit") or {}
    if ideal:
        d, t = ideal["distance_m"], ideal["smoothness_rad"]
        L += ["", "Yardstick: a flight along exactly the intended orbit (one revolution) would "
              f"be {_f(d['orbit_mean'])} m long and turn {_f(t['orbit_mean'])} rad on "
              f"average, {_pct(d['reduction'])} in distance and {_pct(t['reduction'])} in "
              "total turning against these manual flights. No completion of the same "
              "revolution can save much more than that, so where those figures are below a "
              "target, the target cannot be met with this metric and these pilots, whatever "
              "the assistant does. (The thesis's 30 % shorter assisted paths for the same "
              "coverage imply manual paths 40 % longer than their orbit; its turning was "
              "summed at the sample rate, where noise dominates.)"]
        w = d.get("manual_over_orbit")
        if w is not None and w > 1.0:
            need = (w * (1.0 - TARGETS["distance_m"]) - 1.0) / (w - 1.0)
            L += ["", f"The manual paths are {w:.2f} times their intended revolution. If the "
                  "hand-flown part is as long per revolution as a manual flight and the "
                  "completion as long as the orbit, the assisted path is "
                  "`f w + (1 - f)` revolutions for a hand fraction `f`, so a "
                  f"{100 * TARGETS['distance_m']:.0f} % shorter path needs the hand-over "
                  + (f"before {100 * need:.0f} % of the revolution" if need > 0 else
                     "before the pilot starts: no assistant can do it with these pilots")
                  + "."]
    return L + [""]


def _tlx_lines(s) -> list[str]:
    if "tlx" not in s:
        if s.get("kind") == "human":
            return ["## NASA-TLX", "", "No TLX forms were found.", ""]
        return ["## NASA-TLX", "",
                "Not simulated: workload is a person's own rating, and a simulated pilot has "
                "none. The thesis found every subscale lower with 3D Autocomplete (Fig. 4.8, "
                "p < 0.005). The human-study toolkit (`autocomplete3d.study.human`) collects "
                "the six subscales (and optional pairwise weights) after every flight, and "
                "`autocomplete3d study analyze DIR` adds them here.", ""]
    t = s["tlx"]
    L = ["## NASA-TLX (0-100, lower is less workload)", "",
         f"{t['forms']} forms, {t['pairs']} pairs.", "",
         "| scale | manual mean | assisted mean | reduction | p (t) | d_z | p (Wilcoxon) | r |",
         "|---|---|---|---|---|---|---|---|"]
    rows = [("raw TLX", t["raw"])]
    if "weighted" in t:
        rows.append(("weighted TLX", t["weighted"]))
    rows += list(t["subscales"].items())
    for name, c in rows:
        tt, w = c.get("t_test") or {}, c.get("wilcoxon") or {}
        L.append(f"| {name} | {_f(c['manual_mean'])} | {_f(c['assisted_mean'])} | "
                 f"{_pct(c['reduction'])} | {_p(c['p_value'])} | {_f(tt.get('cohens_dz'))} | "
                 f"{_p(w.get('p_value'))} | {_f(w.get('rank_biserial'))} |")
    return L + [""]


# --------------------------------------------------------------------------- plots
def plot_bars(summary: Mapping[str, Any], path: str | Path) -> Path:
    """Bars of manual vs assisted means per shape and overall, error bars one SD, for time,
    distance and total turning; the thesis's means (time, distance) as markers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    groups = [*SHAPE_NAMES, "all"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    x = np.arange(len(groups))
    for ax, (metric, (label, unit)) in zip(axes, METRICS.items(), strict=True):
        for j, (cond, color) in enumerate((("manual", "tab:orange"), ("assisted", "tab:blue"))):
            means, sds = [], []
            for g in groups:
                c = summary["metrics" if g == "all" else "per_shape"]
                c = c[metric] if g == "all" else c[g][metric]
                means.append(np.nan if c[f"{cond}_mean"] is None else c[f"{cond}_mean"])
                sds.append(0.0 if c[f"{cond}_sd"] is None else c[f"{cond}_sd"])
            ax.bar(x + (j - 0.5) * 0.38, means, 0.38, yerr=sds, capsize=3, color=color,
                   label=cond)
            if metric != "smoothness_rad":
                th = [THESIS[g][metric][cond] if g != "all" else np.nan for g in groups]
                ax.plot(x + (j - 0.5) * 0.38, th, "k_", ms=14, mew=2,
                        label="thesis (humans)" if j == 0 else None)
        ax.set_xticks(x, groups)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.set_title(f"{label} per trial (mean +- 1 sd)")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(loc="lower left", fontsize=8)
    who = "human participants" if summary.get("kind") == "human" else "simulated pilots"
    fig.suptitle(f"Manual vs 3D Autocomplete: {who} ({summary['pairs']} pairs)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _outline(prim: Any, n: int = 48) -> list[np.ndarray]:
    """World polylines (k, 3) outlining a primitive: rings and generators, or box edges."""
    lines = []
    if hasattr(prim, "size_x"):
        hx, hy, hz = 0.5 * prim.size_x, 0.5 * prim.size_y, prim.size_z
        c = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)])
        for z in (0.0, hz):
            lines.append(np.column_stack([c, np.full(len(c), z)]))
        lines += [np.array([[x, y, 0.0], [x, y, hz]]) for x, y in c[:4]]
    else:
        cone = not hasattr(prim, "radius")
        r0, h = (prim.base_radius if cone else prim.radius), prim.height
        th = np.linspace(0.0, 2.0 * math.pi, n)
        for z in np.linspace(0.0, h, 5):
            r = r0 * (1.0 - z / h) if cone else r0
            lines.append(np.column_stack([r * np.cos(th), r * np.sin(th), np.full(n, z)]))
        for a in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False):
            r1 = 0.0 if cone else r0
            lines.append(np.array([[r0 * math.cos(a), r0 * math.sin(a), 0.0],
                                   [r1 * math.cos(a), r1 * math.sin(a), h]]))
    return [prim.pose.world_from_local(q) for q in lines]


def plot_trajectories(examples: Sequence[tuple[str, Any, Mapping[str, FlightPath]]],
                      path: str | Path) -> Path:
    """Like the thesis's Fig. 4.9: for each example ``(title, task, {condition: path})`` a row
    of two 3D panels, manual (left) and with 3D Autocomplete (right; pilot in blue, autopilot
    in green), over the shape and its intended orbit (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    rows = max(1, len(examples))
    fig = plt.figure(figsize=(10, 4.2 * rows))
    for i, (title, task, paths) in enumerate(examples):
        ref = task.sample_path(0.2)
        for j, cond in enumerate(("manual", "assisted")):
            ax = fig.add_subplot(rows, 2, 2 * i + j + 1, projection="3d")
            for q in _outline(task.primitive):
                ax.plot(q[:, 0], q[:, 1], q[:, 2], color="0.6", lw=0.6)
            ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=0.8, label="intended orbit")
            fp = paths.get(cond)
            if fp is not None:
                p, auto = fp.position, fp.autopilot
                ax.plot(p[:, 0], p[:, 1], p[:, 2], color="tab:orange" if cond == "manual"
                        else "tab:blue", lw=1.6, label="pilot")
                if auto.any():
                    q = np.where(auto[:, None], p, np.nan)
                    ax.plot(q[:, 0], q[:, 1], q[:, 2], color="tab:green", lw=2.2,
                            label="autopilot")
                ax.scatter(*p[0], color="k", s=12)
            ax.set_title(f"{title}: {'manual' if cond == 'manual' else '3D Autocomplete'}",
                         fontsize=9)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.set_zlabel("z [m]")
            ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _examples(records, tasks, paths) -> list:
    """One example trial per shape: the first whose suggestion was accepted, else the first."""
    out = []
    for shape in SHAPE_NAMES:
        keys = [r.key for r in records if r.shape == shape and r.condition == "assisted"
                and r.key in paths and r.key in tasks]
        good = [r.key for r in records if r.shape == shape and r.condition == "assisted"
                and r.accepted and r.key in paths and r.key in tasks]
        if keys:
            k = (good or keys)[0]
            out.append((f"{k} ({shape})", tasks[k], paths[k]))
    return out


def write_report(
    out: str | Path,
    records: Sequence[FlightRecord],
    *,
    tasks: Mapping[str, Any] | None = None,
    paths: Mapping[str, Mapping[str, FlightPath]] | None = None,
    tlx: Sequence[Mapping] | None = None,
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``trials.csv``, ``summary.json``, ``bars.png``, ``trajectories.png`` (when
    ``tasks`` and ``paths``, keyed by trial key, are given) and ``report.md`` to ``out``;
    return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_trials_csv(out / "trials.csv", records)
    summary = analyse(records, tlx=tlx, meta=meta)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    figures = [plot_bars(summary, out / "bars.png").name]
    ex = _examples(records, tasks or {}, paths or {})
    if ex:
        figures.append(plot_trajectories(ex, out / "trajectories.png").name)
    (out / "report.md").write_text(render_markdown(summary, figures))
    return summary
