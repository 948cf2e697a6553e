"""Flights that begin with a take-off and a flight to the object: the recogniser and the fit of
two source trees side by side, on the same logs, in one run.

    .venv/bin/python benchmarks/bench_approaches.py --data DIR [--base SRC] [--seed 0]
        [--config JSON]

Every motion of ``DIR`` (``autocomplete3d dataset generate``; simulated pilots, starting on
the orbit) is given as generated and after each approach below, prepended to its velocity
commands (and to its positions, for the fit), seeded by ``--seed``:

* 5 s of hover (sticks near rest, 0.01 m/s noise);
* a climb from the ground straight up to the orbit's start (1 m/s), then 1 s of hover;
* a straight transit of 3-15 m, from a bearing within 75 degrees of the outward radius at
  the orbit's start (a pilot flying to the object);
* a curved transit of 3-15 m (a quadratic Bezier, bent by 20-50 % of its length);
* a take-off at the object's centre, 1 s of hover, and the leg out to the orbit's start;
* 4 s of straight flight along the first command (a transit meeting the orbit at a tangent,
  as in ``bench_robustness.py``).

Transits fly at the motion's median horizontal speed. Each source tree (this one, and
``--base``, by default ``/work/main/src``) runs in its own process on the same logs with the
shipped model: streaming (as ``predict``) committed right / wrong among all logs and the
median angle of orbit flown at the commit (true angle round the object; a commit during the
approach counts as 0), ``--whole`` accuracy (as ``predict --whole``), and the ``complete``
error (true shape given; the log cut at a seeded 200-300 degrees of orbit, one revolution
completed, mean distance to the intended orbit over its radius, p50 / p90). ``--config``
overrides :class:`RecogniserConfig` fields of this tree (a JSON object), to compare settings.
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

HERE = Path(__file__).resolve().parent.parent / "src"
VARIANTS = ("as generated", "hover 5 s", "climb from ground", "straight 3-15 m",
            "curved 3-15 m", "from the centre", "tangent 4 s")


def _leg(points: np.ndarray, speed: float, dt: float) -> np.ndarray:
    """Velocity commands (k, 3) that fly the polyline ``points`` (m, 3) at ``speed`` m/s."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    k = max(1, int(s[-1] / speed / dt))
    q = np.linspace(0.0, s[-1], k + 1)
    pos = np.column_stack([np.interp(q, s, points[:, j]) for j in range(3)])
    return np.diff(pos, axis=0) / dt


def approach(m, kind: str, rng: np.random.Generator) -> np.ndarray:
    """The velocity commands (k, 3) of an approach ending at the start of motion ``m``."""
    t, v = np.asarray(m.t, float), np.asarray(m.velocity, float)
    dt = float(np.median(np.diff(t)))
    speed = max(float(np.median(np.linalg.norm(v[:, :2], axis=1))), 0.3)
    x0 = np.asarray(m.position[0], float)
    centre = np.asarray(m.truth["primitive"]["pose"]["position"], float)
    out = x0[:2] - centre[:2]
    out = out / max(np.linalg.norm(out), 1e-9)
    here = np.zeros(3)
    hover = rng.normal(0.0, 0.01, (int(1.0 / dt), 3))
    if kind == "as generated":
        return np.zeros((0, 3))
    if kind == "hover 5 s":
        return rng.normal(0.0, 0.01, (int(5.0 / dt), 3))
    if kind == "climb from ground":
        k = int(max(x0[2], 0.5) / dt)
        return np.vstack([np.tile([0.0, 0.0, 1.0], (k, 1)) + rng.normal(0.0, 0.02, (k, 3)), hover])
    if kind in ("straight 3-15 m", "curved 3-15 m"):
        dist = rng.uniform(3.0, 15.0)
        a = rng.uniform(-math.radians(75.0), math.radians(75.0))
        c, s = math.cos(a), math.sin(a)
        u = np.array([c * out[0] - s * out[1], s * out[0] + c * out[1], 0.0])
        far = here + u * dist
        if kind.startswith("straight"):
            return _leg(np.array([far, here]), speed, dt)
        bend = np.array([-u[1], u[0], 0.0]) * rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.5)
        ctrl = here + u * dist * 0.5 + bend * dist
        w = np.linspace(0.0, 1.0, 200)[:, None]
        return _leg((1 - w) ** 2 * far + 2 * w * (1 - w) * ctrl + w * w * here, speed, dt)
    if kind == "from the centre":
        k = int(max(x0[2], 0.5) / dt)
        foot = np.array([centre[0] - x0[0], centre[1] - x0[1], 0.0])
        return np.vstack([np.tile([0.0, 0.0, 1.0], (k, 1)), hover,
                          _leg(np.array([foot, here]), speed, dt)])
    if kind == "tangent 4 s":
        return np.tile(v[0], (int(4.0 / dt), 1))
    raise ValueError(kind)


def make_logs(data: str, seed: int) -> dict:
    """Every motion of ``data`` after every approach: arrays for the workers."""
    from autocomplete3d.dataset.io import load_dataset
    from autocomplete3d.types import SHAPES

    rng = np.random.default_rng(seed)
    motions = load_dataset(data).motions
    logs = {"variant": [], "shape": [], "k0": [], "cut": [], "radius": []}
    arrays = {}
    for vi, kind in enumerate(VARIANTS):
        for mi, m in enumerate(motions):
            t, v, x = (np.asarray(a, float) for a in (m.t, m.velocity, m.position))
            extra = approach(m, kind, rng)
            k0 = len(extra)
            dt = float(np.median(np.diff(t)))
            tt = np.concatenate([t[0] - dt * np.arange(k0, 0, -1), t])
            vv = np.vstack([extra, v])
            back = np.cumsum(extra[::-1] * dt, axis=0)[::-1]  # from each approach sample to x0
            xx = np.vstack([x[0] - back, x])
            phi = np.asarray(m.orbit_angle, float)
            i = int(np.searchsorted(phi, math.radians(rng.uniform(200.0, 300.0))))
            task = m.task()
            key = f"{vi}_{mi}"
            arrays[f"t{key}"], arrays[f"v{key}"], arrays[f"x{key}"] = tt, vv, xx
            arrays[f"phi{key}"] = np.concatenate([np.zeros(k0), phi])
            cut = -1
            if 20 <= i < len(t) - 1:
                cut = k0 + i + 1
                arrays[f"intended{key}"] = task.intended_path(
                    np.linspace(phi[i], phi[i] + 2 * math.pi, 3000))
                logs["radius"].append(task.mean_axis_distance_m(arrays[f"intended{key}"]))
            else:
                logs["radius"].append(math.nan)
            logs["variant"].append(vi)
            logs["shape"].append(SHAPES.index(m.shape))
            logs["k0"].append(k0)
            logs["cut"].append(cut)
    return {"logs": logs, "arrays": arrays}


def worker(path: str, config: str | None) -> None:
    """Run this process's source tree on the logs of ``path``; print the results as JSON."""
    from autocomplete3d.complete import complete_motion, completion_error
    from autocomplete3d.recognise import (
        RecogniserConfig,
        classify_whole,
        default_classifier,
        recognise_many,
    )
    from autocomplete3d.types import SHAPES

    data = np.load(path)
    logs = json.loads(str(data["logs"]))
    cfg = RecogniserConfig(**json.loads(config)) if config else RecogniserConfig()
    clf = default_classifier()
    n = len(logs["shape"])
    keys = [f"{logs['variant'][j]}_{j % (n // len(VARIANTS))}" for j in range(n)]
    streams = [(data[f"t{k}"], data[f"v{k}"]) for k in keys]
    res = recognise_many(streams, clf, cfg)
    out = {"label": [], "angle": [], "whole": [], "complete": []}
    for j, (k, r) in enumerate(zip(keys, res, strict=True)):
        out["label"].append(-1 if r.label is None else SHAPES.index(r.label))
        out["angle"].append(None if r.decided_at is None else float(data[f"phi{k}"][r.decided_at]))
        t, v = streams[j]
        out["whole"].append(int(np.argmax(classify_whole(v, clf, t=t, config=cfg))))
        cut = logs["cut"][j]
        err = None
        if cut > 0:
            try:
                c = complete_motion(t[:cut], data[f"x{k}"][:cut], SHAPES[logs["shape"][j]])
                err = completion_error(c.positions, data[f"intended{k}"], logs["radius"][j])
            except ValueError:
                err = None
        out["complete"].append(err)
    print(json.dumps(out))


def _run(src: str, path: str, config: str | None) -> dict:
    env = dict(os.environ, PYTHONPATH=src)
    cmd = [sys.executable, __file__, "--worker", path] + (["--config", config] if config else [])
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", help="dataset directory")
    ap.add_argument("--base", default="/work/main/src", help="the source tree to compare with")
    ap.add_argument("--this", default=str(HERE), help="this source tree (e.g. a copy, so that "
                    "editing the tree during a run does not change it)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the approaches and cuts")
    ap.add_argument("--config", action="append", default=None,
                    help="RecogniserConfig overrides for this tree (JSON); repeat for several runs")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.config[0] if args.config else None)
        return
    if not args.data:
        ap.error("--data is required")
    sys.path.insert(0, args.this)
    made = make_logs(args.data, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "logs.npz")
        np.savez(path, logs=json.dumps(made["logs"]), **made["arrays"])
        runs = {"base": _run(args.base, path, None)}
        for j, config in enumerate(args.config or [None]):
            runs["this" if not j else f"this{j}"] = _run(args.this, path, config)
    logs = made["logs"]
    shape = np.array(logs["shape"])
    variant = np.array(logs["variant"])
    n = int(np.sum(variant == 0))
    print(f"\n## {n} motions of {args.data} (simulated pilots), each after every approach; "
          f"base = {args.base}, this = {args.this}")
    for j, config in enumerate(args.config or []):
        print(f"   {'this' if not j else f'this{j}'}: {config}")
    print(f"\n{'log':<20}{'tree':<7}{'right':>7}{'wrong':>7}{'median deg':>11}{'in appr.':>9}"
          f"{'--whole':>9}{'complete p50/p90':>18}")
    for vi, kind in enumerate(VARIANTS):
        sel = variant == vi
        for name, r in runs.items():
            lab = np.array(r["label"])[sel]
            y = shape[sel]
            com = lab >= 0
            angles = np.array(r["angle"], dtype=object)[sel]
            ang = [0.0 if a is None else a for a, c in zip(angles, com, strict=True) if c]
            in_app = sum(1 for a, c in zip(angles, com, strict=True) if c and (a is None or a <= 0.0))
            whole = np.mean(np.array(r["whole"])[sel] == y)
            errs = np.array([e for e in np.array(r["complete"], dtype=object)[sel] if e is not None],
                            dtype=float)
            med = math.degrees(float(np.median(ang))) if ang else math.nan
            print(f"{kind if name == 'base' else '':<20}{name:<7}{np.mean(com & (lab == y)):>7.2f}"
                  f"{np.mean(com & (lab != y)):>7.2f}{med:>11.0f}{in_app:>9d}{whole:>9.3f}"
                  f"{np.median(errs):>11.3f} / {np.percentile(errs, 90):.3f}")
    print("\n(right / wrong: share of all logs committed to the right / a wrong label; median deg: "
          "orbit flown at the commit, a commit during the approach as 0; in appr.: commits during "
          "the approach; complete: error over the radius, true shape given)")


if __name__ == "__main__":
    main()
