"""Gallery of fits and completions per class, written to docs/img/fit_gallery.png.

Each panel: a simulated pilot's partial motion (cut after 200-300 deg), our completion (one
revolution, starting at the vehicle), the thesis baseline's continuation and the pilot's
intended orbit, with the completion errors (fraction of the orbit radius) in the title.

    .venv/bin/python benchmarks/gallery_fits.py [--per-class 2] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from autocomplete3d.complete import complete_motion, completion_error  # noqa: E402
from autocomplete3d.geometry.fit import fit_helix_thesis  # noqa: E402
from autocomplete3d.geometry.helices import sample_by_arc_length  # noqa: E402
from autocomplete3d.types import SHAPES  # noqa: E402
from bench_fit import make_cases  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--per-class", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs/img/fit_gallery.png"))
    args = ap.parse_args()
    cases = make_cases(args.per_class, args.seed)
    fig = plt.figure(figsize=(5.0 * args.per_class, 4.6 * len(SHAPES)))
    for k, (shape, t, x, intended, radius, skill, _) in enumerate(cases):
        ax = fig.add_subplot(len(SHAPES), args.per_class, k + 1, projection="3d")
        c = complete_motion(t, x, shape)
        th = fit_helix_thesis(t, x, shape)
        th_path = sample_by_arc_length(th.params, 0.0, 2 * math.pi, 0.1)
        e_ours = completion_error(c.positions, intended, radius)
        e_th = completion_error(th_path, intended, radius)
        ax.plot(*x.T, color="0.4", lw=1.5, label="partial motion")
        ax.plot(*intended.T, color="tab:green", lw=1.0, ls=":", label="intended orbit")
        ax.plot(*th_path.T, color="tab:red", lw=1.0, ls="--", label="thesis baseline")
        ax.plot(*c.positions.T, color="tab:blue", lw=1.8, label="completion (ours)")
        ax.scatter(*x[-1], color="k", s=15)
        rel = "reliable" if c.fit.reliable else "UNRELIABLE"
        ax.set_title(f"{shape.value} ({skill} pilot), {rel}\n"
                     f"error ours {e_ours:.3f} / thesis {e_th:.3f}", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        pts = np.vstack([x, intended, c.positions])
        mid, half = pts.mean(axis=0), 0.55 * np.ptp(pts, axis=0).max()
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Simulated pilots (seed {args.seed}): partial motion, completion and intended orbit",
                 fontsize=11)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
