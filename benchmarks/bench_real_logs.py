"""The shipped model on public flight logs of real orbits (``scripts/real_logs.json``).

    python benchmarks/bench_real_logs.py [--data /work/data/real] [--cut-deg 250]

Bring the files first with ``scripts/fetch_real_logs.py``; entries whose file is missing are
listed and skipped. Each log becomes a velocity log and a position log (ENU; velocities as
logged, else the positions' derivative) and goes through the CLI as a user would run it:

* ``predict --json``: the streaming label (in brackets where it abstained: the shape its last
  decision leant to), its probability, the sample it was decided at and the orbit angle
  turned by then (about the orbit's fitted centre, from where the manifest
  says the orbit begins; negative: decided during the approach);
* ``predict --json --whole``: the label and probability of the whole log;
* ``complete --json --shape <true shape>`` on the log cut where the orbit has turned
  ``--cut-deg``: the completion against the rest of the orbit as actually flown (one
  revolution from the cut, or to the orbit's end), as :func:`complete.completion_error` (the
  symmetric mean nearest distance over the orbit's radius).

The orbit's centre and radius are a circle fit of the horizontal positions of the part the
manifest marks as orbiting (every log here circles a vertical axis); the reading, the orbit
and the cut are in ``_real_logs.py``, shared with ``bench_cross_family.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _real_logs import (  # noqa: E402
    MANIFEST,
    completion_cut,
    orbit_track,
    present_entries,
    read_entry,
)
from autocomplete3d.complete import completion_error  # noqa: E402
from autocomplete3d.logs import POSITION_COLUMNS, VELOCITY_COLUMNS, write_log  # noqa: E402


def cli(*args: str) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = subprocess.run([sys.executable, "-m", "autocomplete3d", *args], capture_output=True,
                         text=True, env=env, timeout=600)
    return [json.loads(line) for line in out.stdout.splitlines() if line.strip()]


def measure(entry: dict, path: Path, work: Path, cut_deg: float) -> dict:
    t, p, v = read_entry(path, entry["reader"])
    track = orbit_track(entry, t, p)
    turned = track.turned_deg  # orbit angle turned since the orbit began
    vel, pos = work / f"{entry['name']}_vel.csv", work / f"{entry['name']}_pos.csv"
    write_log(vel, t, v, VELOCITY_COLUMNS)
    out = {"name": entry["name"], "shape": entry["shape"], "n": len(t),
           "duration_s": float(t[-1] - t[0]), "orbit_from": track.orbit_from,
           "radius_m": track.radius_m, "orbit_deg": track.total_deg, "vel": vel}
    try:
        cut = completion_cut(track, cut_deg)
    except ValueError as exc:
        out["complete"] = {"error": str(exc)}
        return out
    i, end = cut.index, cut.end
    rest = p[i:end + 1]
    write_log(pos, t[: i + 1], p[: i + 1], POSITION_COLUMNS)
    r = cli("complete", "--json", "--shape", entry["shape"], "--revolutions",
            f"{cut.revolutions:.4f}", str(pos))[0]
    if "error" in r:
        out["complete"] = {"error": r["error"]}
    else:
        comp = np.array(r["completion"], dtype=float)
        fitted = r["params"].get("radius_m")
        out["complete"] = {"error_over_radius": completion_error(comp, rest, track.radius_m),
                           "reliable": r["reliable"], "fit_radius_m": fitted,
                           "cut_deg": cut.cut_deg, "rest_deg": cut.rest_deg}
    out["turned"] = turned
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("/work/data/real"))
    ap.add_argument("--manifest", type=Path, default=MANIFEST)
    ap.add_argument("--cut-deg", type=float, default=250.0,
                    help="orbit angle turned where complete is given the log")
    args = ap.parse_args(argv)
    present, missing = present_entries(args.data, args.manifest)
    if missing:
        print(f"missing from {args.data} (run scripts/fetch_real_logs.py): {', '.join(missing)}")
    if not present:
        print("no logs to measure")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        rows = [measure(e, f, Path(tmp), args.cut_deg) for e, f in present]
        files = [str(r["vel"]) for r in rows]
        streaming = cli("predict", "--json", "--workers", "1", *files)
        whole = cli("predict", "--json", "--whole", "--workers", "1", *files)
    print(f"{'log':<26} {'shape':<8} {'n':>5} {'dur_s':>6} {'orbit@':>6} {'r_m':>5} "
          f"{'turn':>5} | {'predict':<10} {'p':>5} {'at':>5} {'deg':>6} | {'--whole':<8} "
          f"{'p':>5} | {'complete':>8} {'cut':>4} {'rest':>4} {'fit_r':>5} rel")
    for r, s, w in zip(rows, streaming, whole, strict=True):
        probs = s.get("probabilities", {})
        lean = max(probs, key=probs.get) if probs else "error"
        label = s.get("label") or f"({lean})"
        p_s = probs.get(s.get("label") or lean, math.nan)
        at = s.get("decided_at")
        deg = float(r["turned"][at]) if at is not None and "turned" in r else math.nan
        c = r["complete"]
        if "error_over_radius" in c:
            comp = (f"{c['error_over_radius']:>8.3f} {c['cut_deg']:>4.0f} {c['rest_deg']:>4.0f} "
                    f"{c['fit_radius_m'] or math.nan:>5.2f} {'yes' if c['reliable'] else 'no'}")
        else:
            comp = c["error"]
        print(f"{r['name']:<26} {r['shape']:<8} {r['n']:>5} {r['duration_s']:>6.1f} "
              f"{r['orbit_from']:>6} {r['radius_m']:>5.2f} {r['orbit_deg']:>5.0f} | "
              f"{label:<10} {p_s:>5.3f} {str(at if at is not None else '-'):>5} {deg:>6.0f} | "
              f"{w.get('label', 'error'):<8} {w['probabilities'][w['label']]:>5.3f} | {comp}")
    errs = [r["complete"]["error_over_radius"] for r in rows
            if "error_over_radius" in r["complete"]]
    right = sum(s.get("label") == r["shape"] for r, s in zip(rows, streaming, strict=True))
    wrong = sum(s.get("label") not in (None, r["shape"])
                for r, s in zip(rows, streaming, strict=True))
    whole_right = sum(w.get("label") == r["shape"] for r, w in zip(rows, whole, strict=True))
    print(f"\nstreaming right {right}/{len(rows)}, wrong {wrong}/{len(rows)}; --whole right "
          f"{whole_right}/{len(rows)}; complete error over radius p50 "
          f"{np.median(errs) if errs else math.nan:.3f}, max "
          f"{max(errs) if errs else math.nan:.3f} ({len(errs)} logs; cut at "
          f"{args.cut_deg:.0f} deg of orbit)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
