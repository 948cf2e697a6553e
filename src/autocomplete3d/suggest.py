"""Display orientation of a suggestion (thesis section 3.1.4).

The thesis shows a suggested motion as one of eight pre-drawn orientations, 0, 45, ..., 315
degrees, chosen as the nearest to the PCA major axis of the partial motion; the exact fitted
overlay (:mod:`autocomplete3d.complete`) is shown beside it.

``angle_deg`` is the heading of the major axis's horizontal projection, in degrees
anticlockwise from east (ENU, seen from above), in [0, 360). A PCA axis has no sign; it is
signed to point along the motion's net horizontal displacement (first to last sample), so
that a helix going left and one going right get opposite headings. When the major axis is
(nearly) vertical its horizontal projection has no heading; the net horizontal displacement
is used instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from autocomplete3d.types import check_times

#: The eight display orientations of the thesis (deg).
DISPLAY_ANGLES_DEG: tuple[int, ...] = (0, 45, 90, 135, 180, 225, 270, 315)


@dataclass(frozen=True, eq=False)
class DisplayOrientation:
    """PCA major axis (3,) unit, its heading ``angle_deg`` in [0, 360) and the nearest of
    :data:`DISPLAY_ANGLES_DEG`."""

    major_axis: np.ndarray
    angle_deg: float
    nearest_deg: int

    def __post_init__(self) -> None:
        a = np.asarray(self.major_axis, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or abs(np.linalg.norm(a) - 1) > 1e-6:
            raise ValueError(f"major_axis must be a unit (3,) vector, got {self.major_axis!r}")
        if not (math.isfinite(self.angle_deg) and 0.0 <= self.angle_deg < 360.0):
            raise ValueError(f"angle_deg must be in [0, 360), got {self.angle_deg!r}")
        if self.nearest_deg not in DISPLAY_ANGLES_DEG:
            raise ValueError(f"nearest_deg must be one of {DISPLAY_ANGLES_DEG}, got {self.nearest_deg!r}")


def nearest_display_angle(angle_deg: float) -> int:
    """Nearest of :data:`DISPLAY_ANGLES_DEG` to ``angle_deg`` (circular; ties go up)."""
    if not math.isfinite(angle_deg):
        raise ValueError(f"angle_deg must be finite, got {angle_deg!r}")
    return int(45 * (math.floor(math.fmod(angle_deg, 360.0) / 45.0 + 0.5) % 8))


def display_orientation(positions: np.ndarray) -> DisplayOrientation:
    """Display orientation of a partial motion ``positions`` (n, 3) m (n >= 2)."""
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) < 2:
        raise ValueError(f"positions must have shape (n, 3) with n >= 2, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions contain NaN or infinite values")
    c = x - x.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    axis = vecs[:, 2]
    if float(np.sqrt(np.mean(np.sum(c * c, axis=1)))) < 1e-9:
        raise ValueError("the positions are all the same point: the motion has no direction")
    disp = x[-1] - x[0]
    horiz = axis[:2]
    if np.hypot(*horiz) < 1e-6:  # vertical major axis: fall back on the horizontal travel
        if np.hypot(*disp[:2]) < 1e-9:
            raise ValueError("the motion has no horizontal extent: its display heading is undefined")
        horiz = disp[:2]
    elif float(horiz @ disp[:2]) < 0:
        axis, horiz = -axis, -horiz
    angle = math.degrees(math.atan2(horiz[1], horiz[0])) % 360.0
    if angle >= 360.0:
        angle = 0.0
    return DisplayOrientation(major_axis=axis / np.linalg.norm(axis), angle_deg=angle,
                              nearest_deg=nearest_display_angle(angle))


def display_orientation_from_velocities(t: np.ndarray, velocities: np.ndarray) -> DisplayOrientation:
    """Display orientation from velocity samples ``t`` (n,) s, ``velocities`` (n, 3) m/s,
    integrated (trapezoid) into positions relative to the first sample."""
    v = np.asarray(velocities, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 2:
        raise ValueError(f"need velocities (n, 3) with n >= 2, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("velocities contain NaN or infinite values")
    t = check_times(t, len(v))
    return display_orientation(cumulative_trapezoid(v, t, axis=0, initial=0.0))
