"""Scale-free orbit geometry for the classifier: distance from a fitted axis, and height.

Input: resampled velocity commands ``(b, n, 3)`` (any speed unit, equally spaced in time)
with the number of real leading samples of each row. Output: ``(b, n, 2)`` channels,
``d / mean(d) - 1`` and ``(z - z_0) / mean(d)``, where ``d`` is each sample's horizontal
distance from an axis fitted to the path integrated from the velocities (the path is known
up to a constant offset and a scale, and neither changes these two channels).

Why: round a cylinder the distance from the axis wanders about a constant (the pilot's
standoff error); round a cone it follows the surface, shrinking while climbing and widening
while descending (by 20-50 % of the base radius a revolution). Curvature from velocities
sees the same thing through a derivative (noisy); the distance from an axis sees it through
an integral. Heights make the cue usable: the trend is of ``d`` against ``z``, and a
level orbit is never a cone's.

The axis is an algebraic fit, one linear least squares per motion (microseconds): a circle
in the horizontal plane whose centre may drift linearly with height (an axis tilted by a
few tens of degrees, to first order) and whose squared radius may change with height::

    x^2 + y^2 = 2 a x + 2 b y + 2 alpha x z + 2 beta y z + c0 + c1 z + c2 z^2

with the centre ``(a + alpha z, b + beta z)``. Coordinates are centred and divided by
the RMS horizontal radius first, and the height terms carry a small ridge penalty so a
level orbit (``z`` constant) is a plain circle fit. Pure NumPy, batched over motions.
"""

from __future__ import annotations

import numpy as np

#: Ridge weight of the height-dependent terms, relative (times sqrt(samples)).
AXIS_RIDGE = 0.03
#: Clip of the relative-height channel (orbit radii).
_HEIGHT_CLIP = 5.0
#: Clip of the relative-distance channel.
_DISTANCE_CLIP = 1.0
#: Which fit coefficients the ridge penalises: the height-dependent ones.
_PENALTY = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])


def path_from_velocity(u: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Integrated path ``(b, n, 3)`` of resampled velocities, starting at 0, held after
    ``valid`` (the padding adds no distance). Units: velocity x one sample interval."""
    b, n, _ = u.shape
    valid = np.asarray(valid, dtype=np.int64)
    if np.all(valid >= n):  # nothing to mask (interpolated motions)
        return np.cumsum(u, axis=1)
    mask = (np.arange(n)[None, :] < valid[:, None])[:, :, None]
    return np.cumsum(u * mask, axis=1)


def axis_channels(u: np.ndarray, valid: np.ndarray, ridge: float = AXIS_RIDGE) -> np.ndarray:
    """Relative distance from the fitted axis and relative height of each sample.

    Parameters
    ----------
    u : np.ndarray, (b, n, 3)
        Resampled velocities (any positive scale), world frame, z up.
    valid : np.ndarray, (b,)
        Number of real leading samples of each row (the rest is padding).
    ridge : float
        Ridge weight of the height terms of the fit (see the module docstring).

    Returns
    -------
    np.ndarray
        ``(b, n, 2)``: ``d / mean(d) - 1`` clipped to [-1, 1] and ``(z - z_0) / mean(d)``
        clipped to [-5, 5]; zero on padding and for a motion without horizontal extent.
    """
    b, n, _ = u.shape
    valid = np.asarray(valid, dtype=np.int64)
    w = (np.arange(n)[None, :] < valid[:, None]).astype(float)
    full = bool(np.all(valid >= n))
    cnt = np.maximum(w.sum(axis=1), 1.0)
    p = path_from_velocity(u, valid)
    # One (b, n) array per coordinate from here: NumPy broadcasts a (b, n, 1) operand over
    # a trailing axis of 3 several times slower than it works on whole (b, n) arrays.
    mean = np.matmul(w[:, None, :], p)[:, 0] / cnt[:, None]
    x, y, z = (p[:, :, k] - mean[:, k:k + 1] for k in range(3))
    if not full:
        x, y, z = x * w, y * w, z * w
    r2 = x * x + y * y
    s = np.sqrt(r2.sum(axis=1) / cnt)
    flat = s < 1e-12
    inv = (1.0 / np.where(flat, 1.0, s))[:, None]
    x, y, z = x * inv, y * inv, z * inv
    r2 *= inv * inv
    cols = np.empty((b, 7, n))  # the design matrix, transposed
    cols[:, 0] = x
    cols[:, 1] = y
    cols[:, 2] = w
    cols[:, 3] = x * z
    cols[:, 4] = y * z
    cols[:, 5] = z
    cols[:, 6] = z * z
    ata = cols @ cols.transpose(0, 2, 1)
    atb = cols @ r2[:, :, None]  # padding rows of cols are zero: they add nothing
    diag = np.arange(7)
    ata[:, diag, diag] += _PENALTY[None, :] * (ridge**2 * cnt[:, None]) + 1e-9
    sol = np.linalg.solve(ata, atb)[:, :, 0]
    dx = x - 0.5 * (sol[:, 0:1] + sol[:, 3:4] * z)
    dy = y - 0.5 * (sol[:, 1:2] + sol[:, 4:5] * z)
    d = np.sqrt(dx * dx + dy * dy)  # not np.hypot: no overflow here, and np.hypot is slow
    mean_d = (d * w).sum(axis=1) / cnt
    ok = ~flat & (mean_d > 1e-9)
    scale = 1.0 / np.where(ok, mean_d, 1.0)[:, None]
    keep = w * ok[:, None]
    out = np.empty((b, n, 2))
    out[:, :, 0] = np.clip(d * scale - 1.0, -_DISTANCE_CLIP, _DISTANCE_CLIP) * keep
    out[:, :, 1] = np.clip((z - z[:, :1]) * scale, -_HEIGHT_CLIP, _HEIGHT_CLIP) * keep
    return out
