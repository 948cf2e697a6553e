"""Reading the public real flight logs of ``scripts/real_logs.json`` for the benchmarks.

Shared by ``bench_real_logs.py`` (which runs them through the CLI) and
``bench_cross_family.py`` (which runs them through the library beside simulated flights):
how a manifest entry's file becomes times, ENU positions and velocities, where its orbit is
and how far round it the vehicle has turned at each sample, and where a partial motion is
cut for ``complete`` and what it is compared against. Needs NumPy only.

The orbit's centre and radius are a circle fit of the horizontal positions of the part the
manifest marks as orbiting (every log here circles a vertical axis).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "scripts" / "real_logs.json"
#: Fewest degrees of orbit left after a cut for a completion to be compared against.
MIN_REST_DEG = 60.0
#: Fewest degrees of orbit before a cut.
MIN_CUT_DEG = 90.0


def read_entry(path: Path, reader: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (n,), ENU positions (n, 3) and velocities (n, 3) of a manifest entry's file."""
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f, delimiter=reader.get("delimiter", ",")))
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r and any(c.strip() for c in r)]
    scale = reader.get("scale", {})

    def column(key: str) -> np.ndarray | None:
        spec = reader.get(key)
        if spec is None:
            return None
        sign = -1.0 if spec.startswith("-") else 1.0
        j = header.index(spec.lstrip("-"))
        return sign * float(scale.get(key, 1.0)) * np.array([float(r[j]) for r in body])

    t = column("t")
    p = np.column_stack([column(k) for k in ("x", "y", "z")])
    if all(reader.get(k) for k in ("vx", "vy", "vz")):
        v = np.column_stack([column(k) for k in ("vx", "vy", "vz")])
    else:
        v = np.gradient(p, t, axis=0)
    return t, p, v


def circle_fit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (2,) and mean radius of points (n, 2): the algebraic (Kasa) circle fit."""
    a = np.column_stack([xy, np.ones(len(xy))])
    sol = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    centre = sol[:2] / 2
    return centre, float(np.linalg.norm(xy - centre, axis=1).mean())


def present_entries(data: Path, manifest: Path = MANIFEST) -> tuple[list[tuple[dict, Path]],
                                                                    list[str]]:
    """The manifest's entries whose file is in ``data`` (with that file), and the names of
    those whose file is missing (``scripts/fetch_real_logs.py`` brings them)."""
    entries = json.loads(Path(manifest).read_text(encoding="utf-8"))["logs"]
    pairs = [(e, Path(data) / Path(e["path"]).name) for e in entries]
    return ([(e, f) for e, f in pairs if f.is_file()],
            [e["name"] for e, f in pairs if not f.is_file()])


@dataclass(frozen=True, eq=False)
class OrbitTrack:
    """Where a log orbits and how far round it has turned.

    ``orbit_from`` / ``orbit_end``: the first orbiting sample and one past the last;
    ``centre`` (2,) m and ``radius_m``: the circle fit of the orbiting part;
    ``turned_deg`` (n,): the orbit angle turned since the orbit began at every sample, in
    the orbit's sense (negative before it began, or when turning the other way).
    """

    orbit_from: int
    orbit_end: int
    centre: np.ndarray
    radius_m: float
    turned_deg: np.ndarray

    @property
    def total_deg(self) -> float:
        """Orbit angle turned from the orbit's start to its last sample."""
        return float(self.turned_deg[self.orbit_end - 1])


def orbit_track(entry: dict, t: np.ndarray, p: np.ndarray) -> OrbitTrack:
    """The :class:`OrbitTrack` of a log read by :func:`read_entry` from the manifest's
    ``orbit`` span (s on the log's times)."""
    orbit = entry["orbit"]
    a = int(np.searchsorted(t, orbit["from_s"]))
    b = len(t) if orbit.get("to_s") is None else int(np.searchsorted(t, orbit["to_s"]))
    centre, radius = circle_fit(p[a:b, :2])
    angle = np.unwrap(np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0]))
    sense = 1.0 if angle[b - 1] >= angle[a] else -1.0
    turned = np.degrees(sense * (angle - angle[a]))
    return OrbitTrack(a, b, centre, radius, turned)


@dataclass(frozen=True)
class CompletionCut:
    """Where a log is cut for ``complete`` and what its completion is compared against.

    ``index``: the last sample given to ``complete`` (the log from its first sample on,
    approach included, as a user's log would be); ``end``: the last sample of the orbit as
    flown that the completion is compared against (one revolution from the cut, or to the
    orbit's end); ``revolutions``: how much to complete (at most 1); ``cut_deg`` /
    ``rest_deg``: the orbit angle turned at the cut, and from the cut to ``end``.
    """

    index: int
    end: int
    revolutions: float
    cut_deg: float
    rest_deg: float


def completion_cut(track: OrbitTrack, cut_deg: float) -> CompletionCut:
    """Cut where the orbit has turned ``cut_deg`` (less when fewer than
    :data:`MIN_REST_DEG` would be left); ``ValueError`` when the orbit is too short to cut
    at :data:`MIN_CUT_DEG` and compare."""
    a, b, turned = track.orbit_from, track.orbit_end, track.turned_deg
    total = track.total_deg
    cut_at = min(cut_deg, total - MIN_REST_DEG)
    if cut_at < MIN_CUT_DEG:
        raise ValueError(f"orbit too short ({total:.0f} deg) to cut and compare")
    i = a + int(np.argmax(turned[a:b] >= cut_at))
    end = i + int(np.argmax(np.append(turned[i:b] >= turned[i] + 360.0, True)))
    end = min(end, b - 1)
    return CompletionCut(i, end, min(1.0, (turned[end] - turned[i]) / 360.0),
                         float(turned[i]), float(turned[end] - turned[i]))
