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


def path_from_velocity(u: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Integrated path ``(b, n, 3)`` of resampled velocities, starting at 0, held after
    ``valid`` (the padding adds no distance). Units: velocity x one sample interval."""
    b, n, _ = u.shape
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
    mask = np.arange(n)[None, :] < valid[:, None]
    cnt = np.maximum(mask.sum(axis=1), 1).astype(float)
    p = path_from_velocity(u, valid)
    centre = (p * mask[:, :, None]).sum(axis=1) / cnt[:, None]
    q = (p - centre[:, None, :]) * mask[:, :, None]
    s = np.sqrt((q[:, :, 0] ** 2 + q[:, :, 1] ** 2).sum(axis=1) / cnt)
    flat = s < 1e-12
    q = q / np.where(flat, 1.0, s)[:, None, None]
    x, y, z = q[:, :, 0], q[:, :, 1], q[:, :, 2]
    w = mask.astype(float)
    cols = np.stack([x, y, w, x * z, y * z, z, z * z], axis=2) * w[:, :, None]
    target = (x * x + y * y) * w
    ata = np.einsum("bni,bnj->bij", cols, cols)
    atb = np.einsum("bni,bn->bi", cols, target)
    pen = np.zeros(7)
    pen[3:] = ridge**2
    ata = ata + pen[None, :, None] * np.eye(7)[None] * cnt[:, None, None]
    ata = ata + 1e-9 * np.eye(7)[None]  # a motion with no real samples stays solvable
    sol = np.linalg.solve(ata, atb[:, :, None])[:, :, 0]
    cx = sol[:, 0:1] / 2.0 + sol[:, 3:4] / 2.0 * z
    cy = sol[:, 1:2] / 2.0 + sol[:, 4:5] / 2.0 * z
    d = np.hypot(x - cx, y - cy)
    mean_d = (d * w).sum(axis=1) / cnt
    ok = ~flat & (mean_d > 1e-9)
    scale = np.where(ok, mean_d, 1.0)[:, None]
    rel = np.clip(d / scale - 1.0, -_DISTANCE_CLIP, _DISTANCE_CLIP)
    height = np.clip((z - z[:, :1]) / scale, -_HEIGHT_CLIP, _HEIGHT_CLIP)
    out = np.stack([rel, height], axis=2) * (w * ok[:, None])[:, :, None]
    return out
