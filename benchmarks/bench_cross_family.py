"""The cross-family table: models side by side on every operator family and on the real logs.

    .venv/bin/python benchmarks/bench_cross_family.py \\
        --model before=/work/models/before --model mix=MODEL_DIR [--model ...] \\
        --data human_a1=DATASET_DIR [--data ...] [--real] [--held-out-pilots] \\
        [--src before=SRC_DIR] [--cut-deg 250] [--json OUT.json] [--plots DIR | --no-plots]

``--model NAME=DIR`` are classifier directories (``autocomplete3d train``); ``--data NAME=DIR``
datasets from ``autocomplete3d dataset generate --family F --approach-share A``; ``--real``
adds the public real logs of ``scripts/real_logs.json`` found in ``--real-data`` (read as
``bench_real_logs.py`` reads them, ``_real_logs.py``). Every model meets every dataset in
one run; each table has one column per model. Measured, per (model, data) cell:

* **streaming**: every log streamed as ``predict --json`` does (``recognise.recognise_many``
  with the model's classifier and the default ``RecogniserConfig``): shares committed to
  the true label / to another / to none, and the median orbit angle at the committing
  sample over committed logs, degrees from the orbit's start (the dataset's
  ``orbit_angle`` from ``orbit_span``'s first sample; a real log's angle round the circle
  fitted to its orbit; negative: decided on the approach), with the share decided before
  the orbit began (``early``);
* **--whole**: accuracy of ``recognise.classify_whole`` with the sample times and the
  model's geometric evidence, as ``predict --whole``;
* **complete**: each position log cut where the orbit has turned ``--cut-deg`` (from its
  first sample, approach included, as a user's log would be) and completed with the true
  shape through ``complete_logs.complete_file``, as ``complete --json --shape`` does; the
  error is ``complete.completion_error`` (symmetric mean nearest distance over the orbit's
  radius) against one revolution of the intended orbit from the cut, as
  ``bench_fit.py`` measures it (a real log: against the rest of the orbit as flown, as
  ``bench_real_logs.py``). The model plays no part in it: one column per source tree;
* **calibration**: the probabilities of every streamed decision (committing or not, up to
  the commit: what streaming computes) against whether their arg max is the true label:
  expected calibration error over 10 equal-width bins (``calibration.reliability_bins``),
  and of the committing decisions alone, how often a commit (p >= the threshold, 0.9) is
  right. With ``--plots`` a reliability diagram per dataset (one panel per model, bars with
  their counts) is written as ``reliability_<data>.png``.

Cones whose taper signal is below the pilot's wander (``cone_taper_signal.taper_signal``:
the rms of the best cylinder about the cone's noise-free intended orbit, against the median
distance of the flown orbit from it; ``--faint-ratio`` times it) cannot be told from
cylinders: they are left out of the label and calibration figures (``n``: the flights
counted) and reported in tables of their own, with their completion error; a last table
gives the label figures of every flight, those cones included.
In a cell, ``(n K)`` says it holds only K flights (``--held-out-pilots``).

``--held-out-pilots``: where a dataset is a model's own training set (its provenance's data
directory or creating command), that cell holds only the test pilots of the model's split
(named in its provenance, else ``training.evidence.held_out_motions``), and the motions of
families it was not trained on (``TrainConfig.families``).

A dataset that holds several families, or flights with and without an approach, gets a row
for each beside its own (``NAME-FAMILY``, ``NAME-approach``, ``NAME-on-orbit``); so do the
real logs.
``--src NAME=DIR``: model NAME runs with the package found in DIR (e.g. a copy of the
sources before a change, ``DIR/autocomplete3d``), in a child process, so code and model
before and after are measured in one run; the child needs a package that reads the
operator families' datasets (``dataset.generate.orbit_span``). ``--json OUT`` writes every
figure, the tables, the reliability bins and each flight's completion for a report script.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # _real_logs, cone_taper_signal

ROOT = Path(__file__).resolve().parents[1]
REAL = "real"
#: Bins of the reliability diagrams and their ECE.
N_BINS = 10
THIS_TREE = "this tree"


# ------------------------------------------------------------------- collecting (any tree)
# What follows up to the metrics also runs in a child process with another package's
# sources (--src): it uses only the package's public functions that predict, complete and
# the dataset reader have had since the operator families came in.

_DATASETS: dict[str, object] = {}


def _load(path: str):
    from autocomplete3d.dataset.io import load_dataset

    key = str(Path(path).resolve())
    if key not in _DATASETS:
        _DATASETS[key] = load_dataset(path)
    return _DATASETS[key]


def _orbit_span(m) -> tuple[int, int]:
    from autocomplete3d.dataset.generate import orbit_span

    return orbit_span(m)


def _family(m) -> str:
    from autocomplete3d.dataset.generate import motion_family

    return motion_family(m)


def _model_trained_on(model_dir: str, ds) -> dict | None:
    """The model's provenance when ``ds`` is its training set, else ``None``."""
    meta = json.loads((Path(model_dir) / "model.json").read_text(encoding="utf-8"))
    prov = meta.get("provenance") or {}
    data = prov.get("data") or {}
    same_dir = data.get("dir") and Path(data["dir"]).resolve() == Path(ds.root).resolve()
    cmd = data.get("created_by_command")
    same_cmd = cmd is not None and cmd == ds.manifest.get("created_by_command")
    return prov if same_dir or same_cmd else None


def held_out(model_dir: str, ds) -> tuple[list, bool]:
    """The motions of ``ds`` the model never saw (all of them unless ``ds`` is its training
    set), and whether any were left out."""
    prov = _model_trained_on(model_dir, ds)
    motions = list(ds.motions)
    if prov is None:
        return motions, False
    settings = prov.get("settings") or {}
    families = settings.get("families")
    test = (prov.get("data") or {}).get("test_pilots")
    if test is None:
        from autocomplete3d.training.evidence import held_out_motions

        split = tuple(settings.get("split", (0.7, 0.15, 0.15)))
        trained = [m for m in motions if families is None or _family(m) in families]
        test = {m.pilot_id for m in held_out_motions(trained, seed=int(settings.get("seed", 0)),
                                                     fractions=split)}
    test = set(test)
    keep = [m for m in motions if m.pilot_id in test
            or (families is not None and _family(m) not in families)]
    return keep, len(keep) < len(motions)


def _sim_flights(data_dir: str) -> list:
    flights = []
    for m in _load(data_dir).motions:
        start, end = _orbit_span(m)
        oa = None if m.orbit_angle is None else np.degrees(
            np.asarray(m.orbit_angle, float) - float(m.orbit_angle[start]))
        flights.append({"id": m.id, "shape": m.shape.value, "family": _family(m),
                        "approach": start > 0, "start": start, "end": end,
                        "t": np.asarray(m.t, float), "v": np.asarray(m.velocity, float),
                        "p": np.asarray(m.position, float), "turned_deg": oa, "motion": m})
    return flights


def _real_flights(real_dir: str) -> list:
    from _real_logs import orbit_track, present_entries, read_entry

    present, _ = present_entries(Path(real_dir))
    flights = []
    for entry, path in present:
        t, p, v = read_entry(path, entry["reader"])
        track = orbit_track(entry, t, p)
        flights.append({"id": entry["name"], "shape": entry["shape"], "family": REAL,
                        "approach": track.orbit_from > 0, "start": track.orbit_from,
                        "end": track.orbit_end - 1, "t": t, "v": v, "p": p,
                        "turned_deg": track.turned_deg, "track": track})
    return flights


def _complete_one(f: dict, cut_deg: float, work: Path) -> dict:
    """The completion error of one flight cut at ``cut_deg`` of orbit (see the docstring)."""
    from autocomplete3d.complete import completion_error
    from autocomplete3d.complete_logs import complete_file
    from autocomplete3d.logs import POSITION_COLUMNS, write_log

    t, p = f["t"], f["p"]
    if "track" in f:  # a real log: against the rest of the orbit as flown
        from _real_logs import completion_cut

        try:
            cut = completion_cut(f["track"], cut_deg)
        except ValueError as exc:
            return {"skipped": str(exc)}
        i, revolutions = cut.index, cut.revolutions
        reference, radius = p[i:cut.end + 1], f["track"].radius_m
    else:  # simulated: against the intended orbit, one revolution from the cut
        turned, s, e = f["turned_deg"], f["start"], f["end"]
        reached = [] if turned is None else np.flatnonzero(turned[s:e + 1] >= cut_deg)
        if not len(reached) or s + int(reached[0]) >= e:
            return {"skipped": f"the orbit never turns {cut_deg:g} deg"}
        i, revolutions = s + int(reached[0]), 1.0
        task = f["motion"].task()
        phi0 = float(f["motion"].orbit_angle[i])
        reference = task.intended_path(np.linspace(phi0, phi0 + 2.0 * math.pi, 3000))
        radius = task.mean_axis_distance_m(reference)
    path = work / f"{f['id']}_pos.csv"
    write_log(path, t[:i + 1], p[:i + 1], POSITION_COLUMNS)
    try:
        r = complete_file(path, f["shape"], revolutions=revolutions)
    except ValueError as exc:
        return {"failed": str(exc)}
    comp = np.asarray(r["completion"], dtype=float)
    return {"error": completion_error(comp, reference, radius), "reliable": bool(r["reliable"]),
            "cut_index": i}


def collect(job: dict) -> dict:
    """Raw per-flight records of one model on every dataset of ``job`` (JSON-ready):
    every streamed decision, the streaming label, the whole-motion probabilities and, with
    ``job["complete"]``, the completion errors."""
    from tqdm import tqdm

    import autocomplete3d
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.recognise import RecogniserConfig, classify_whole, recognise_many
    from autocomplete3d.types import SHAPES

    names = [s.value for s in SHAPES]
    clf = MotionClassifier.load(job["model"])
    config = RecogniserConfig()
    out = {"package": str(Path(autocomplete3d.__file__).resolve().parent), "data": {}}
    for spec in job["data"]:
        every = _real_flights(spec["real"]) if spec["dir"] is None else _sim_flights(spec["dir"])
        flights, filtered = every, False
        if spec["dir"] is not None and job["held_out_pilots"]:
            keep, filtered = held_out(job["model"], _load(spec["dir"]))
            kept = {m.id for m in keep}
            flights = [f for f in every if f["id"] in kept]
        label = f"{job['name']} on {spec['name']}"
        results = recognise_many([(f["t"], f["v"]) for f in flights], clf, config)
        rows = []
        for f, res in zip(tqdm(flights, desc=f"{label}: --whole", unit="log", leave=False),
                          results, strict=True):
            k = res.decided_at
            angle = None
            if k is not None and f["turned_deg"] is not None:
                angle = float(f["turned_deg"][int(k)])
            whole = classify_whole(f["v"], clf, t=f["t"], config=config)
            rows.append({
                "id": f["id"], "y": names.index(f["shape"]), "family": f["family"],
                "approach": bool(f["approach"]),
                "label": -1 if res.label is None else names.index(res.label.value),
                "decided_at": None if k is None else int(k),
                "early": k is not None and int(k) < f["start"], "angle_deg": angle,
                "decisions": [[float(x) for x in r.probabilities] + [bool(r.committed)]
                              for r in res.recognitions],
                "whole": [float(x) for x in whole],
            })
        done = None
        if job["complete"]:  # no model takes part: every flight, held out or not
            with tempfile.TemporaryDirectory() as tmp:
                done = {f["id"]: _complete_one(f, job["cut_deg"], Path(tmp)) for f in tqdm(
                    every, desc=f"{spec['name']}: complete", unit="log", leave=False)}
        out["data"][spec["name"]] = {"rows": rows, "held_out_only": filtered, "complete": done}
    return out


def _collect_in_child(job: dict, src: str) -> dict:
    """:func:`collect` in a child process whose package is the one in ``src``."""
    with tempfile.TemporaryDirectory() as tmp:
        jpath, opath = Path(tmp) / "job.json", Path(tmp) / "out.json"
        jpath.write_text(json.dumps(job), encoding="utf-8")
        env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
        subprocess.run([sys.executable, __file__, "--collect-job", str(jpath),
                        "--collect-out", str(opath)], env=env, check=True)
        return json.loads(opath.read_text(encoding="utf-8"))


# ------------------------------------------------------------------------------ metrics
def faint_cones(data_dir: str, ratio: float = 1.0) -> dict[str, dict]:
    """Taper signal and wander (m) of every cone motion of a dataset, by id, with whether
    the signal is below ``ratio`` times the wander (``faint``)."""
    from tqdm import tqdm

    from cone_taper_signal import taper_signal

    cones = [m for m in _load(data_dir).motions if m.shape.value == "cone"]
    out = {}
    for m in tqdm(cones, desc=f"taper signal of {Path(data_dir).name}", unit="cone", leave=False):
        signal, wander = taper_signal(m)
        out[m.id] = {"signal_m": signal, "wander_m": wander, "faint": signal < ratio * wander}
    return out


def _q(values, q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def streaming_metrics(rows: list) -> dict:
    """Shares committed right / wrong / abstaining, decided early, median decision angle."""
    n = len(rows)
    if n == 0:
        return {"n": 0}
    right = sum(r["label"] == r["y"] for r in rows)
    wrong = sum(r["label"] not in (-1, r["y"]) for r in rows)
    angles = [r["angle_deg"] for r in rows if r["label"] >= 0 and r["angle_deg"] is not None]
    return {"n": n, "right": right / n, "wrong": wrong / n, "abstain": 1 - (right + wrong) / n,
            "early": sum(r["early"] for r in rows) / n,
            "median_angle_deg": float(np.median(angles)) if angles else None}


def whole_metrics(rows: list) -> dict:
    if not rows:
        return {"n": 0}
    return {"n": len(rows),
            "accuracy": float(np.mean([int(np.argmax(r["whole"])) == r["y"] for r in rows]))}


def calibration_metrics(rows: list) -> dict:
    """ECE and reliability bins of every streamed decision and of the committing ones."""
    from autocomplete3d.calibration import reliability_bins

    def bins(decisions):
        p = np.array([d[:3] for d, _ in decisions], dtype=float).reshape(-1, 3)
        y = np.array([y for _, y in decisions], dtype=int)
        return reliability_bins(p.max(axis=1), p.argmax(axis=1) == y, N_BINS)

    every = [(d, r["y"]) for r in rows for d in r["decisions"]]
    commits = [(d, r["y"]) for r in rows for d in r["decisions"] if d[3]]
    b_all, b_commit = bins(every), bins(commits)
    right = [int(np.argmax(d[:3])) == y for d, y in commits]
    return {"decisions": b_all.n, "ece": None if b_all.n == 0 else b_all.ece,
            "bins": b_all.to_dict(), "commits": b_commit.n,
            "commit_ece": None if b_commit.n == 0 else b_commit.ece,
            "commit_right": float(np.mean(right)) if right else None,
            "commit_confidence": (float(np.mean([max(d[:3]) for d, _ in commits]))
                                  if commits else None),
            "commit_bins": b_commit.to_dict()}


def complete_metrics(results: list) -> dict:
    """Completion error p50 / p90 over the radius and the share reliable, of the flights
    that could be completed (``n`` of ``of``)."""
    done = [c for c in results if "error" in c]
    errs = [c["error"] for c in done]
    return {"n": len(errs), "of": len(results),
            "p50": _q(errs, 50), "p90": _q(errs, 90),
            "reliable": float(np.mean([c["reliable"] for c in done])) if done else None}


def cell_metrics(rows: list, faint: dict) -> dict:
    """Every figure of one (model, data) cell; faint cones apart."""
    told = [r for r in rows if not faint.get(r["id"], {}).get("faint", False)]
    apart = [r for r in rows if faint.get(r["id"], {}).get("faint", False)]
    return {"streaming": streaming_metrics(told), "whole": whole_metrics(told),
            "calibration": calibration_metrics(told),
            "all_flights": {"streaming": streaming_metrics(rows), "whole": whole_metrics(rows)},
            "faint_cones": {"n": len(apart), "streaming": streaming_metrics(apart),
                            "whole": whole_metrics(apart)}}


# ------------------------------------------------------------------------------ tables
def _f(x, fmt: str = ".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _table(title: str, columns: list[str], rows: list[tuple[str, str, list[str]]]) -> str:
    lines = [f"### {title}", "", "| flights | n | " + " | ".join(columns) + " |",
             "|---|---|" + "---|" * len(columns)]
    lines += [f"| {name} | {n} | " + " | ".join(cells) + " |" for name, n, cells in rows]
    return "\n".join(lines)


def render_tables(report: dict) -> dict[str, str]:
    """The markdown tables of a report (one per metric group, models side by side)."""
    models = list(report["models"])
    data = report["datasets"]
    cells = report["cells"]
    trees = report["complete"]

    def held(m, d, block) -> str:
        return f" (n {block['n']})" if cells[m][d]["held_out_only"] else ""

    def stream_cell(m, d):
        s = cells[m][d]["metrics"]["streaming"]
        if not s["n"]:
            return "-"
        return (f"{s['right']:.2f} / {s['wrong']:.2f} / {s['abstain']:.2f}, "
                f"{_f(s['median_angle_deg'], '.0f')}° (early {s['early']:.2f})"
                + held(m, d, s))

    def whole_cell(m, d):
        w = cells[m][d]["metrics"]["whole"]
        return _f(w.get("accuracy")) + held(m, d, w)

    def calib_cell(m, d):
        c = cells[m][d]["metrics"]["calibration"]
        return (f"{_f(c['ece'], '.3f')} ({c['decisions']}); commits right "
                f"{_f(c['commit_right'])} of {c['commits']}, ECE {_f(c['commit_ece'], '.3f')}"
                + held(m, d, cells[m][d]["metrics"]["streaming"]))

    def faint_cell(m, d):
        fc = cells[m][d]["metrics"]["faint_cones"]
        s, w = fc["streaming"], fc["whole"]
        if not fc["n"]:
            return "-"
        return (f"{s['right']:.2f} / {s['wrong']:.2f} / {s['abstain']:.2f}; "
                f"whole {_f(w.get('accuracy'))}")

    def all_cell(m, d):
        a = cells[m][d]["metrics"]["all_flights"]
        s, w = a["streaming"], a["whole"]
        if not s["n"]:
            return "-"
        return (f"{s['right']:.2f} / {s['wrong']:.2f} / {s['abstain']:.2f}, "
                f"{_f(s['median_angle_deg'], '.0f')}°; whole {_f(w.get('accuracy'))}"
                + held(m, d, s))

    def rows_of(fn, told: bool = True):
        """One row per dataset; n: its flights (without the cones left out, if ``told``)."""
        return [(d["label"], str(d["n"] - d["faint"] if told else d["n"]),
                 [fn(m, d["name"]) for m in models]) for d in data]

    tree_names = list(trees)
    tree_cols = [f"{', '.join(trees[k]['models'])} ({k})" for k in tree_names]

    def complete_rows(which):
        out = []
        for d in data:
            cols = []
            for k in tree_names:
                c = trees[k]["data"][d["name"]][which]
                cols.append("-" if not c["n"] else
                            f"{_f(c['p50'], '.3f')} / {_f(c['p90'], '.3f')} ({c['n']}/{c['of']}, "
                            f"reliable {_f(c['reliable'])})")
            out.append((d["label"], str(d["n"]), cols))
        return out

    cut = report["settings"]["cut_deg"]
    ratio = report["settings"]["faint_ratio"]
    return {
        "streaming": _table(
            "Streaming (predict): right / wrong / abstain, median decision angle of orbit",
            models, rows_of(stream_cell)),
        "whole": _table("predict --whole: accuracy", models, rows_of(whole_cell)),
        "complete": _table(
            f"complete (true shape, cut at {cut:g}° of orbit): error over the radius "
            "p50 / p90 (completed / flights); one column per source tree (no model is used)",
            tree_cols, complete_rows("all")),
        "calibration": _table(
            f"Calibration: ECE of every streamed decision ({N_BINS} bins; decisions); "
            "share of commits right, ECE of the commits", models, rows_of(calib_cell)),
        "faint_cones": "\n\n".join([
            _table(f"Cones whose taper signal is below {ratio:g} x the pilot's wander (left "
                   "out above): "
                   "streaming right / wrong / abstain; whole accuracy",
                   models, [(d["label"], str(d["faint"]), [faint_cell(m, d["name"])
                                                        for m in models]) for d in data]),
            _table("Those cones' completion error over the radius p50 / p90", tree_cols,
                   [(d["label"], str(d["faint"]), cols)
                    for d, (_, _, cols) in zip(data, complete_rows("faint"), strict=True)])]),
        "all_flights": _table(
            "Every flight, those cones included: streaming right / wrong / abstain, median "
            "decision angle; --whole accuracy", models, rows_of(all_cell, told=False)),
    }


# ------------------------------------------------------------------------------ plots
def plot_reliability(report: dict, name: str, out: Path) -> None:
    """Reliability diagram of every model on dataset ``name``: one panel per model, the
    share right per confidence bin against the diagonal, each bar with its count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(report["models"])
    fig, axes = plt.subplots(1, len(models), figsize=(3.6 * len(models), 3.8), squeeze=False)
    label = next(d["label"] for d in report["datasets"] if d["name"] == name)
    for ax, m in zip(axes[0], models, strict=True):
        c = report["cells"][m][name]["metrics"]["calibration"]
        b = c["bins"]
        edges = np.array(b["edges"])
        width = np.diff(edges)
        acc = np.array([np.nan if a is None else a for a in b["accuracy"]])
        conf = np.array([np.nan if a is None else a for a in b["confidence"]])
        full = np.isfinite(acc)
        ax.bar(edges[:-1][full], acc[full], width=width[full], align="edge", color="tab:blue",
               edgecolor="white", label="share right")
        ax.bar(edges[:-1][full], np.abs(conf - acc)[full], bottom=np.minimum(acc, conf)[full],
               width=width[full], align="edge", facecolor="none", edgecolor="tab:red",
               hatch="//", lw=0.8, label="gap to mean confidence")
        ax.plot([0, 1], [0, 1], "k--", lw=1)
        top = np.maximum(acc, conf)
        for lo, w, h, k in zip(edges[:-1][full], width[full], top[full],
                               np.array(b["counts"])[full], strict=True):
            ax.text(lo + w / 2, min(h, 0.97) + 0.015, str(k), ha="center", fontsize=7)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.08)
        ax.set_xlabel("confidence (top probability)")
        ax.set_title(f"{m}: ECE {_f(c['ece'], '.3f')} ({c['decisions']})", fontsize=9)
    axes[0][0].set_ylabel("share right")
    axes[0][0].legend(loc="upper left", fontsize=7)
    fig.suptitle(f"Streamed decisions on {label}", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------ main
def _named(specs: list[str], what: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for s in specs:
        name, sep, path = s.partition("=")
        if not sep:
            name, path = Path(s).name, s
        if not name or not path:
            raise SystemExit(f"{what} must be NAME=DIR; got {s!r}")
        if name in out:
            raise SystemExit(f"{what} name {name!r} given twice")
        out[name] = path
    return out


def _describe(name: str, path: str) -> dict:
    ds = _load(path)
    cfg = ds.manifest.get("config") or {}
    fams = sorted({_family(m) for m in ds.motions})
    share = float(cfg.get("approach_share", 0.0))
    return {"name": name, "dir": path, "n": len(ds),
            "label": f"{name} ({'+'.join(fams)}, approach share {share:g})",
            "families": fams, "approach_share": share}


def subsets(described: list[dict], specs: list[dict]) -> list[tuple[dict, str, set | None]]:
    """Every dataset as a row (ids ``None``: all its flights), followed by a row per family
    when it holds several and a row each for the flights with and without an approach when
    it holds both: ``(row, dataset name, ids of its flights)``."""
    out = []
    for d, spec in zip(described, specs, strict=True):
        flights = _real_flights(spec["real"]) if spec["dir"] is None else _sim_flights(spec["dir"])
        out.append((d, d["name"], None))
        parts = []
        families = sorted({f["family"] for f in flights})
        if len(families) > 1:
            parts += [(fam, fam, {f["id"] for f in flights if f["family"] == fam})
                      for fam in families]
        if len({f["approach"] for f in flights}) > 1:
            parts += [(key, text, {f["id"] for f in flights if f["approach"] == flag})
                      for key, text, flag in (("approach", "with an approach", True),
                                              ("on-orbit", "starting on the orbit", False))]
        for key, text, ids in parts:
            out.append(({"name": f"{d['name']}-{key}", "of": d["name"], "n": len(ids),
                         "label": f"{d['name']}: {text}"}, d["name"], ids))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", default=[], metavar="NAME=DIR",
                    help="a classifier directory (repeat)")
    ap.add_argument("--data", action="append", default=[], metavar="NAME=DIR",
                    help="a dataset directory (repeat)")
    ap.add_argument("--real", action="store_true", help="add the public real logs")
    ap.add_argument("--real-data", type=Path, default=Path("/work/data/real"),
                    help="where scripts/fetch_real_logs.py put the real logs")
    ap.add_argument("--held-out-pilots", action="store_true",
                    help="on a model's own training set, only its held-out test pilots")
    ap.add_argument("--src", action="append", default=[], metavar="NAME=DIR",
                    help="model NAME runs with the package in DIR (a child process)")
    ap.add_argument("--cut-deg", type=float, default=250.0,
                    help="orbit angle turned where complete is given the log")
    ap.add_argument("--faint-ratio", type=float, default=1.0,
                    help="a cone is told apart from cylinders when its taper signal is at "
                         "least this times the pilot's wander")
    ap.add_argument("--json", type=Path, default=None, help="write every figure here")
    ap.add_argument("--plots", type=Path, default=ROOT / "docs" / "results" / "img",
                    help="directory of the reliability diagrams")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--collect-job", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--collect-out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.collect_job:  # the child of --src
        out = collect(json.loads(args.collect_job.read_text(encoding="utf-8")))
        args.collect_out.write_text(json.dumps(out), encoding="utf-8")
        return 0

    models = _named(args.model, "--model")
    datasets = _named(args.data, "--data")
    srcs = _named(args.src, "--src")
    if not models:
        raise SystemExit("give at least one --model NAME=DIR")
    if not datasets and not args.real:
        raise SystemExit("give at least one --data NAME=DIR, or --real")
    if REAL in datasets:
        raise SystemExit(f"--data name {REAL!r} is kept for the real logs")
    for m in srcs:
        if m not in models:
            raise SystemExit(f"--src {m}: no --model of that name")
        if not (Path(srcs[m]) / "autocomplete3d" / "__init__.py").is_file():
            raise SystemExit(f"--src {m}: no autocomplete3d package in {srcs[m]!r}")
    for m, path in models.items():
        if not (Path(path) / "model.json").is_file():
            raise SystemExit(f"--model {m}: no model.json in {path!r}")
    for d, path in datasets.items():
        if not (Path(path) / "manifest.json").is_file():
            raise SystemExit(f"--data {d}: no dataset (manifest.json) in {path!r}")
    specs = [{"name": k, "dir": v} for k, v in datasets.items()]
    described = [_describe(k, v) for k, v in datasets.items()]
    if args.real:
        from _real_logs import present_entries

        present, missing = present_entries(args.real_data)
        if missing:
            print(f"missing from {args.real_data} (run scripts/fetch_real_logs.py): "
                  f"{', '.join(missing)}")
        if present:
            specs.append({"name": REAL, "dir": None, "real": str(args.real_data)})
            described.append({"name": REAL, "dir": str(args.real_data), "n": len(present),
                              "label": "real logs (scripts/real_logs.json)",
                              "families": [REAL], "approach_share": None})
    if not (math.isfinite(args.faint_ratio) and args.faint_ratio >= 0):
        raise SystemExit(f"--faint-ratio must be >= 0; got {args.faint_ratio}")
    if not (math.isfinite(args.cut_deg) and 0 < args.cut_deg < 360):
        raise SystemExit(f"--cut-deg must be in (0, 360); got {args.cut_deg}")
    faint = {d: faint_cones(p, args.faint_ratio) for d, p in datasets.items()}
    groups = subsets(described, specs)
    for d, parent, ids in groups:
        fd = faint.get(parent, {})
        d["faint"] = sum(v["faint"] for k, v in fd.items() if ids is None or k in ids)

    tree_of = {m: srcs.get(m, THIS_TREE) for m in models}
    raw = {}
    completed: set[str] = set()
    for m, path in models.items():
        tree = tree_of[m]
        job = {"name": m, "model": path, "data": specs, "held_out_pilots": args.held_out_pilots,
               "complete": tree not in completed, "cut_deg": args.cut_deg}
        raw[m] = _collect_in_child(job, tree) if m in srcs else collect(job)
        raw[m]["tree"], raw[m]["completed"] = tree, job["complete"]
        completed.add(tree)

    report: dict = {
        "settings": {"cut_deg": args.cut_deg, "held_out_pilots": args.held_out_pilots,
                     "faint_ratio": args.faint_ratio,
                     "threshold": 0.9, "n_bins": N_BINS},
        "models": {m: {"dir": p, "src": tree_of[m], "package": raw[m]["package"]}
                   for m, p in models.items()},
        "datasets": [d for d, _, _ in groups], "cells": defaultdict(dict), "complete": {},
        "faint_cones": faint,
    }
    for m in models:
        for d, parent, ids in groups:
            block = raw[m]["data"][parent]
            rows = [r for r in block["rows"] if ids is None or r["id"] in ids]
            report["cells"][m][d["name"]] = {
                "held_out_only": block["held_out_only"],
                "metrics": cell_metrics(rows, faint.get(parent, {}))}
    for m in models:  # completion: once per source tree, on every flight of each dataset
        if not raw[m]["completed"]:
            continue
        tree = report["complete"].setdefault(raw[m]["tree"], {"models": [], "data": {}})
        for d, parent, ids in groups:
            done = {k: v for k, v in raw[m]["data"][parent]["complete"].items()
                    if ids is None or k in ids}
            fd = faint.get(parent, {})
            tree["data"][d["name"]] = {
                "all": complete_metrics(list(done.values())),
                "faint": complete_metrics([v for k, v in done.items()
                                           if fd.get(k, {}).get("faint")]),
                "per_flight": done}
    for k, tree in report["complete"].items():
        tree["models"] = [m for m in models if tree_of[m] == k]
    report["cells"] = dict(report["cells"])
    tables = render_tables(report)
    report["tables"] = tables
    print()
    for text in tables.values():
        print(text, end="\n\n")
    if not args.no_plots:
        for d, _, _ in groups:
            out = args.plots / f"reliability_{d['name']}.png"
            plot_reliability(report, d["name"], out)
            print(f"wrote {out}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1), encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
