"""Plot sample simulated manual flights per class in 3D: docs/img/sample_flights.png.

One panel per class (cylinder, cone, box); in each, a few pilots of different skills fly
random tasks round one random primitive (some tilted): the primitive as a wireframe, the
intended orbit dashed, the flown path solid, the start marked.

Usage::

    .venv/bin/python benchmarks/plot_sample_flights.py [--seed 0] [--out docs/img/sample_flights.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from autocomplete3d.sim.orbits import random_task
from autocomplete3d.sim.pilots import SKILLS, PilotParams
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.world import Box, Cone, Cylinder, random_primitive
from autocomplete3d.types import SHAPES

COLOURS = {"novice": "tab:red", "intermediate": "tab:orange", "skilled": "tab:green",
           "expert": "tab:blue"}


def wireframe(prim, n: int = 40) -> list[np.ndarray]:
    """Polylines (k, 3) in the world tracing the primitive's edges and a few rings."""
    lines = []
    if isinstance(prim, Box):
        a, b, h = 0.5 * prim.size_x, 0.5 * prim.size_y, prim.size_z
        sq = np.array([[a, b], [-a, b], [-a, -b], [a, -b], [a, b]])
        for z in (0.0, h):
            lines.append(np.column_stack([sq, np.full(5, z)]))
        for x, y in sq[:4]:
            lines.append(np.array([[x, y, 0.0], [x, y, h]]))
    else:
        th = np.linspace(0.0, 2 * math.pi, n)
        for z in np.linspace(0.0, prim.height, 5):
            r = prim.radius if isinstance(prim, Cylinder) else prim.base_radius * (
                1 - z / prim.height)
            lines.append(np.column_stack([r * np.cos(th), r * np.sin(th), np.full(n, z)]))
        for a in np.linspace(0.0, 2 * math.pi, 9)[:-1]:
            r = prim.radius if isinstance(prim, Cylinder) else prim.base_radius
            top = r if isinstance(prim, Cylinder) else 0.0
            lines.append(np.array([[r * math.cos(a), r * math.sin(a), 0.0],
                                   [top * math.cos(a), top * math.sin(a), prim.height]]))
    return [prim.pose.world_from_local(line) for line in lines]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="docs/img/sample_flights.png")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(args.seed)
    fig = plt.figure(figsize=(15, 6.4))
    for col, shape in enumerate(SHAPES):
        ax = fig.add_subplot(1, 3, col + 1, projection="3d")
        tilt = math.radians(15.0) if col != 1 else 0.0
        prim = random_primitive(rng, shape, np.zeros(3), max_tilt_rad=tilt)
        if isinstance(prim, Cone):  # keep the panel readable: a cone with a clear slope
            prim = Cone(min(prim.base_radius, 3.0), max(prim.height, 5.0), prim.pose)
        for line in wireframe(prim):
            ax.plot(*line.T, color="0.6", lw=0.6)
        lim = []
        for k, skill in enumerate((SKILLS[0], SKILLS[3])):
            task = random_task(rng, prim, vertical=(1, -1)[k], direction=(1, -1)[k])
            flight = fly(task, PilotParams.random(rng, skill), seed=int(rng.integers(2**31)))
            c = COLOURS[skill.value]
            ax.plot(*flight.intended_path(0.1).T, "--", color=c, lw=0.9, alpha=0.7)
            ax.plot(*flight.position.T, color=c, lw=1.6,
                    label=f"{skill.value}: {'anti' if task.direction > 0 else ''}clockwise, "
                          f"{'climbing' if task.vertical > 0 else 'descending'}, "
                          f"{flight.duration_s:.0f} s, {flight.path_length_m:.0f} m")
            ax.scatter(*flight.position[0], color=c, s=25, marker="o")
            lim.append(flight.position)
        pts = np.vstack(lim)
        centre = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
        half = 0.5 * float((pts.max(axis=0) - pts.min(axis=0)).max())
        centre[2] = max(centre[2], half)  # the ground z = 0 at the bottom at most
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"{shape.value} (dashed: intended orbit)")
        ax.set_xlabel("x east [m]")
        ax.set_ylabel("y north [m]")
        ax.set_zlabel("z up [m]")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), fontsize=8, frameon=False)
    fig.suptitle("Simulated manual flights (tum_simulator vehicle; seed "
                 f"{args.seed}): novice and expert pilots per class")
    fig.subplots_adjust(left=0.02, right=0.97, bottom=0.14, top=0.9, wspace=0.12)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
