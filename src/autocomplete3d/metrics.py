"""Flight metrics of the thesis's objective evaluation (§4.5.2): time, distance, smoothness,
plus the minimum clearance from the obstacles.

* **time** ``duration_s``: last minus first sample time, s.
* **distance** ``distance_m``: length of the flown polyline, the sum of ``|p[i+1] - p[i]|``, m.
* **smoothness** ``smoothness_rad``: the total absolute turning of the path, rad. The path is
  first resampled at a fixed arc-length spacing ``spacing_m`` (default 0.25 m, linear
  interpolation along the polyline, both ends kept), so neither the sample rate nor hovering
  (many samples at one place) changes it; it is then the sum over consecutive displacement
  vectors ``d[j] = q[j+1] - q[j]`` of the angle between ``d[j]`` and ``d[j+1]``,
  ``atan2(|d[j] x d[j+1]|, d[j] . d[j+1])``, each in ``[0, pi]``. One level revolution of a
  circle gives ``2 pi``; wobble adds to it; lower is smoother. The thesis summed turning at its
  sample rate, which is why its figures are thousands of radians; ours are comparable across
  rates and pilots, not with its table.
* **minimum clearance** ``min_clearance_m``: the smallest gap between the airframe sphere
  (radius ``vehicle_radius_m``) and any primitive of the scene over the samples, m (negative:
  overlap); ``None`` without a scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from autocomplete3d.geometry.arc import arc_from_segments, path_length, segment_lengths

__all__ = [
    "DEFAULT_SPACING_M",
    "FlightMetrics",
    "flight_metrics",
    "path_length_m",
    "resample_by_arc_length",
    "smoothness_rad",
    "min_clearance_m",
]

#: Resampling spacing of the smoothness metric, m: coarse enough to ignore centimetre jitter,
#: fine enough to follow the corners of a box orbit with a 1 m standoff.
DEFAULT_SPACING_M = 0.25


def _positions(positions: Any) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    return p


def _spacing(spacing_m: float) -> float:
    s = float(spacing_m)
    if not (math.isfinite(s) and s > 0.0):
        raise ValueError(f"spacing_m must be a positive finite length, got {spacing_m!r}")
    return s


def path_length_m(positions: Any) -> float:
    """Length (m) of the polyline through ``positions`` (n, 3) m; 0 for fewer than 2 points."""
    p = _positions(positions)
    if len(p) < 2:
        return 0.0
    return path_length(p)


def resample_by_arc_length(positions: Any, spacing_m: float = DEFAULT_SPACING_M) -> np.ndarray:
    """Points (k, 3) m at arc lengths ``0, h, 2h, ...`` along the polyline (n, 3), plus its end.

    Zero-length segments (hovering) are skipped; a path shorter than ``spacing_m`` gives its
    two ends (or one point if it has no length).
    """
    p = _positions(positions)
    h = _spacing(spacing_m)
    if len(p) == 0:
        return p.copy()
    seg = segment_lengths(p)
    keep = np.concatenate([[True], seg > 0.0])
    p, seg = p[keep], seg[seg > 0.0]
    cum = arc_from_segments(seg)
    total = float(cum[-1])
    if total == 0.0:
        return p[:1].copy()
    s = np.arange(0.0, total, h)
    if total - s[-1] > 1e-9 * max(1.0, total):
        s = np.append(s, total)
    return np.column_stack([np.interp(s, cum, p[:, k]) for k in range(3)])


def smoothness_rad(positions: Any, spacing_m: float = DEFAULT_SPACING_M) -> float:
    """Total absolute turning (rad) of the path (n, 3) m resampled every ``spacing_m`` m.

    The sum of the angles between consecutive displacement vectors of the resampled path (see
    the module docstring); 0 for a straight line, about ``2 pi`` per level revolution.
    """
    q = resample_by_arc_length(positions, spacing_m)
    if len(q) < 3:
        return 0.0
    d = np.diff(q, axis=0)
    cross = np.linalg.norm(np.cross(d[:-1], d[1:]), axis=1)
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    return float(np.arctan2(cross, dot).sum())


def min_clearance_m(positions: Any, scene: Any, vehicle_radius_m: float = 0.0) -> float:
    """Smallest gap (m) between the airframe sphere and the scene's primitives over the path.

    ``scene`` has ``signed_distance(points (n, 3)) -> (n,)`` (a Scene, a primitive, ...);
    the result is ``min(signed_distance) - vehicle_radius_m`` (+inf for an empty scene).
    """
    p = _positions(positions)
    r = float(vehicle_radius_m)
    if not (math.isfinite(r) and r >= 0.0):
        raise ValueError(f"vehicle_radius_m must be >= 0, got {vehicle_radius_m!r}")
    if len(p) == 0:
        raise ValueError("positions is empty: no clearance to measure")
    d = np.asarray(scene.signed_distance(p), dtype=float).reshape(-1)
    return float(d.min()) - r


@dataclass(frozen=True)
class FlightMetrics:
    """The objective metrics of one flight (SI units; see the module docstring).

    Parameters
    ----------
    duration_s : time from the first to the last sample, s.
    distance_m : distance flown, m.
    smoothness_rad : total absolute turning at ``spacing_m`` resampling, rad.
    min_clearance_m : smallest airframe gap to the obstacles, m; ``None`` without a scene.
    spacing_m : resampling spacing of the smoothness, m.
    """

    duration_s: float
    distance_m: float
    smoothness_rad: float
    min_clearance_m: float | None
    spacing_m: float = DEFAULT_SPACING_M

    def __post_init__(self) -> None:
        for name in ("duration_s", "distance_m", "smoothness_rad"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.min_clearance_m is not None:
            c = float(self.min_clearance_m)
            if math.isnan(c):
                raise ValueError("min_clearance_m must not be NaN")
            object.__setattr__(self, "min_clearance_m", c)
        object.__setattr__(self, "spacing_m", _spacing(self.spacing_m))

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready dict of the metrics."""
        return {"duration_s": self.duration_s, "distance_m": self.distance_m,
                "smoothness_rad": self.smoothness_rad, "min_clearance_m": self.min_clearance_m,
                "spacing_m": self.spacing_m}


def flight_metrics(
    t: Any,
    positions: Any,
    scene: Any = None,
    vehicle_radius_m: float = 0.0,
    spacing_m: float = DEFAULT_SPACING_M,
) -> FlightMetrics:
    """The :class:`FlightMetrics` of a flight sampled at times ``t`` (n,) s, ``positions``
    (n, 3) m; clearance from ``scene`` (anything with ``signed_distance``) if given."""
    p = _positions(positions)
    tt = np.asarray(t, dtype=float)
    if tt.shape != (len(p),):
        raise ValueError(f"t must have shape ({len(p)},) to match positions, got {tt.shape}")
    if len(p) < 1:
        raise ValueError("a flight needs at least one sample")
    if not np.all(np.isfinite(tt)) or np.any(np.diff(tt) < 0.0):
        raise ValueError("t must be finite and non-decreasing")
    clearance = None
    if scene is not None and getattr(scene, "primitives", (None,)):
        clearance = min_clearance_m(p, scene, vehicle_radius_m)
    return FlightMetrics(
        duration_s=float(tt[-1] - tt[0]),
        distance_m=path_length_m(p),
        smoothness_rad=smoothness_rad(p, spacing_m),
        min_clearance_m=clearance,
        spacing_m=spacing_m,
    )
