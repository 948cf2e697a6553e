"""Speed and agreement of the world's signed distances against a generic baseline.

The baseline is the textbook route for solids of revolution: reduce to the meridian
half-plane and take the nearest segment of the meridian polyline (all segments at once,
broadcast over ``(n, segments, 2)``); boxes use the ``(n, 3)`` column formula. The package
uses closed forms on contiguous coordinate rows. Both must agree to rounding.

Run: ``.venv/bin/python benchmarks/bench_world.py [--n 10000] [--repeat 7]``
"""

from __future__ import annotations

import argparse
import math
import timeit
from functools import partial

import numpy as np

from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Scene


def _polyline(q2: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, ab = vertices[:-1], vertices[1:] - vertices[:-1]
    t = np.clip(np.einsum("nsk,sk->ns", q2[:, None, :] - a, ab) / (ab * ab).sum(1), 0.0, 1.0)
    c = a + t[:, :, None] * ab
    d = np.linalg.norm(q2[:, None, :] - c, axis=2)
    best = d.argmin(axis=1)
    rows = np.arange(len(q2))
    return d[rows, best], c[rows, best]


def baseline(prim, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (n,) and closest surface point (n, 3) by the generic route."""
    local = (points - prim.pose.position) @ prim.pose.rotation
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    if isinstance(prim, Box):
        half = 0.5 * np.array([prim.size_x, prim.size_y, prim.size_z])
        q = local - [0.0, 0.0, half[2]]
        d = np.abs(q) - half
        sd = np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)
        c = np.clip(q, -half, half)
        rows = np.flatnonzero((d <= 0.0).all(axis=1))
        k = d[rows].argmax(axis=1)
        c[rows, k] = np.where(q[rows, k] >= 0.0, half[k], -half[k])
        c += [0.0, 0.0, half[2]]
    else:
        rho = np.hypot(x, y)
        if isinstance(prim, Cylinder):
            r, h = prim.radius, prim.height
            verts = np.array([[0.0, 0.0], [r, 0.0], [r, h], [0.0, h]])
            inside = (rho <= r) & (z >= 0.0) & (z <= h)
        else:
            r, h = prim.base_radius, prim.height
            verts = np.array([[0.0, 0.0], [r, 0.0], [0.0, h]])
            inside = (z >= 0.0) & (rho * h <= r * (h - z))
        dist, c2 = _polyline(np.column_stack([rho, z]), verts)
        sd = np.where(inside, -dist, dist)
        safe = np.where(rho > 0, rho, 1.0)
        ux, uy = np.where(rho > 0, x / safe, 1.0), np.where(rho > 0, y / safe, 0.0)
        c = np.column_stack([c2[:, 0] * ux, c2[:, 0] * uy, c2[:, 1]])
    return sd, c @ prim.pose.rotation.T + prim.pose.position


def _base_sd(prim, pts: np.ndarray) -> np.ndarray:
    return baseline(prim, pts)[0]


def _base_cp(prim, pts: np.ndarray) -> np.ndarray:
    return baseline(prim, pts)[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="points per query")
    ap.add_argument("--repeat", type=int, default=7, help="timing repeats (best is kept)")
    args = ap.parse_args()

    rng = np.random.default_rng(0)
    prims = [
        Cylinder(2.0, 6.0, Pose.random(rng, [3.0, -2.0, 0.0], 0.6)),
        Cone(3.0, 8.0, Pose.random(rng, [-4.0, 1.0, 0.0], 0.6)),
        Box(4.0, 3.0, 7.0, Pose.random(rng, [0.0, 5.0, 0.0], 0.6)),
    ]

    def best_ms(fn) -> float:
        number = 20
        return min(timeit.repeat(fn, number=number, repeat=args.repeat)) / number * 1e3

    print(f"n = {args.n} points per query; best of {args.repeat}; ms per call")
    head = (f"{'query':24s} {'baseline ms':>12s} {'package ms':>11s} {'speed-up':>9s}"
            f" {'max |diff| m':>13s}")
    print(head)
    print("-" * len(head))
    for prim in prims:
        pts = prim.centroid() + rng.uniform(-1.5, 1.5, (args.n, 3)) * prim.bounding_radius
        sd_b, cp_b = baseline(prim, pts)
        sd_p, cp_p = prim.signed_distance(pts), prim.closest_point(pts)
        # Closest points may differ on ties; compare the distances they realise.
        cp_diff = np.abs(np.linalg.norm(pts - cp_b, axis=1) - np.linalg.norm(pts - cp_p, axis=1))
        rows = [
            ("signed_distance", partial(_base_sd, prim, pts), partial(prim.signed_distance, pts),
             np.abs(sd_b - sd_p).max()),
            ("closest_point", partial(_base_cp, prim, pts), partial(prim.closest_point, pts),
             cp_diff.max()),
        ]
        for name, base_fn, pkg_fn, diff in rows:
            tb, tp = best_ms(base_fn), best_ms(pkg_fn)
            print(f"{prim.kind.value + ' ' + name:24s} {tb:12.3f} {tp:11.3f} {tb / tp:8.1f}x"
                  f" {diff:13.2e}")
    scene = Scene(tuple(prims))
    pts = rng.uniform(-15.0, 15.0, (args.n, 3))
    t_scene = best_ms(lambda: scene.collides(pts, margin=1.0))
    t_base = best_ms(lambda: np.min([baseline(p, pts)[0] for p in prims], axis=0) < 1.0)
    print(f"{'scene (3) collides':24s} {t_base:12.3f} {t_scene:11.3f} {t_base / t_scene:8.1f}x"
          f" {'':>13s}")
    print(f"(load average {', '.join(f'{x:.2f}' for x in _loadavg())}; timings are noisy "
          "on a shared machine)")


def _loadavg() -> tuple[float, ...]:
    try:
        import os

        return os.getloadavg()
    except (OSError, AttributeError):
        return (math.nan,)


if __name__ == "__main__":
    main()
