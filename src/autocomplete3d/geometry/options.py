"""What a helix fit is given: the checks of a partial motion (and, in
:class:`FitOptions`, how to fit it)."""

from __future__ import annotations

import math

import numpy as np

from autocomplete3d.types import check_times

#: Fewest samples accepted by the fitters.
MIN_POINTS = 8
#: Coordinates beyond this (m) are a unit or parsing mistake, not a flight.
MAX_ABS_COORD_M = 1e7


def check_motion(t: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate a partial motion; return float copies of ``t`` (n,) s and ``positions`` (n, 3) m."""
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if len(x) < MIN_POINTS:
        raise ValueError(f"need at least {MIN_POINTS} samples to fit a helix, got {len(x)}")
    t = check_times(t, len(x)).copy()
    if not np.all(np.isfinite(x)):
        bad = int(np.argmax(~np.all(np.isfinite(x), axis=1)))
        raise ValueError(f"positions contain NaN or infinite values (first at sample {bad})")
    big = float(np.max(np.abs(x)))
    if big > MAX_ABS_COORD_M:
        raise ValueError(f"positions are implausibly large (|coordinate| = {big:.3g} m > {MAX_ABS_COORD_M:g} m)")
    c = x - x.mean(axis=0)
    sv = np.linalg.svd(c, compute_uv=False)
    if sv[0] < 1e-6 * math.sqrt(len(x)):
        raise ValueError("the positions are all (nearly) the same point: there is no motion to fit")
    if sv[1] < 1e-6 * sv[0]:
        raise ValueError("the positions are collinear: a straight line is not an orbit")
    return t.copy(), x.copy()
