"""Initial guesses for helix fits that do not depend on luck.

The axis comes from the velocity differences (a helix's velocity varies only perpendicular
to its axis), from the position PCA and from the world vertical; centre and radius from a
Hyper circle fit in the plane perpendicular to the axis (Kasa's fit is biased on short arcs);
angular rate and phase from a line fit of the unwrapped angle against time; pitch, taper and
box sizes from line fits and extents in that frame. Positions here are already centred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autocomplete3d.geometry.frames import rot_z, rotation_from_axis, wrap_angle
from autocomplete3d.geometry.helices import TWO_PI
from autocomplete3d.types import Shape


@dataclass(frozen=True, eq=False)
class Guess:
    """A starting point: frame, origin (3,) m, signed rate, phase and shape parameters."""

    rotation: np.ndarray
    translation: np.ndarray
    direction: int
    angular_rate_radps: float
    phase0_rad: float
    shape_params: tuple[float, ...]
    source: str


def circle_fit_hyper(xy: np.ndarray) -> tuple[float, float, float]:
    """Hyper algebraic circle fit (Al-Sharadqah and Chernov 2009) of points (n, 2).

    Returns ``(cx, cy, r)`` in m. Unbiased to second order on short arcs, unlike Kasa.
    Raises ``ValueError`` when the points are collinear (no finite circle).
    """
    mean = xy.sum(axis=0) / len(xy)  # xy.mean(axis=0)'s value, for less
    x, y = (xy - mean).T
    z = x * x + y * y
    zm = float(z.mean())
    if zm <= 0:
        raise ValueError("circle fit: all points coincide")
    zc = np.stack([z, x, y, np.ones_like(x)], axis=1)
    m = zc.T @ zc / len(x)
    n_inv = np.array(  # inverse of the Hyper constraint matrix for centred data
        [[0.0, 0.0, 0.0, 0.5], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 0.0, -2.0 * zm]]
    )
    vals, vecs = np.linalg.eig(n_inv @ m)
    vals = vals.real
    a = vecs[:, int(np.argmin(np.where(vals >= -1e-10 * abs(vals).max(), vals, np.inf)))].real
    if abs(a[0]) < 1e-12 * np.linalg.norm(a):
        raise ValueError("circle fit: points are collinear")
    cx, cy = -a[1] / (2 * a[0]), -a[2] / (2 * a[0])
    r2 = cx * cx + cy * cy - a[3] / a[0]
    r = math.sqrt(max(r2, 0.0))
    return float(cx + mean[0]), float(cy + mean[1]), float(r)


def axis_from_velocities(t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Unit axis (3,): least-varying direction of finite-difference velocities."""
    n = len(t)
    lag = max(1, n // 40)  # differences over ~1/40 of the record: smooths sensor noise
    v = (positions[lag:] - positions[:-lag]) / (t[lag:] - t[:-lag])[:, None]
    v = v - v.mean(axis=0)
    _, vecs = np.linalg.eigh(v.T @ v)
    return vecs[:, 0]


def axis_from_positions(positions: np.ndarray) -> np.ndarray:
    """Unit normal (3,) of the best-fit plane of the positions (smallest PCA axis)."""
    c = positions - positions.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    return vecs[:, 0]


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Slope and intercept (at x = 0) of a least-squares line."""
    n = len(x)
    xm, ym = float(x.sum()) / n, float(y.sum()) / n
    dx = x - xm
    den = float(dx @ dx)
    slope = float(dx @ (y - ym)) / den if den > 0 else 0.0
    return slope, ym - slope * xm


def _unwrap(a: np.ndarray) -> np.ndarray:
    """``numpy.unwrap`` of angles (n,) rad, without its generality (and overhead)."""
    d = np.diff(a)
    d = wrap_angle(d)
    out = np.empty_like(a)
    out[0] = a[0]
    np.cumsum(d, out=out[1:])
    out[1:] += a[0]
    return out


def box_u_from_angle(a: float, b: float, rc: float, angle: np.ndarray) -> np.ndarray:
    """Perimeter parameter (n,) in ``[0, 2 pi)`` of the points of a rounded rectangle at polar
    ``angle`` (n,) rad: where the ray from the centre crosses it (closed form, per quadrant)."""
    rc = min(max(rc, 0.0), a, b)
    half_pi = 0.5 * math.pi
    psi = np.mod(angle, TWO_PI)
    q = np.minimum(np.floor(psi / half_pi), 3.0)
    f = psi - q * half_pi
    odd = (q == 1) | (q == 3)
    f = np.where(odd, half_pi - f, f)  # mirrored into the first quadrant
    c, s = np.cos(f), np.sin(f)
    l1, l2 = b - rc, half_pi * rc
    quarter = a + b + (half_pi - 2.0) * rc
    cx, cy = a - rc, b - rc  # corner circle centre
    side = s * a <= c * l1  # the ray meets x = a below the corner
    top = s * cx >= c * b  # ... or y = b left of it
    with np.errstate(divide="ignore", invalid="ignore"):
        g_side = a * s / c
        g_top = l1 + l2 + cx - b * c / s
        ec = c * cx + s * cy
        r = ec + np.sqrt(np.maximum(ec * ec - (cx * cx + cy * cy) + rc * rc, 0.0))
        phi = np.arctan2(r * s - cy, r * c - cx)
    # np.clip's values through minimum/maximum (cheaper calls; this runs per start and fit)
    g_arc = l1 + rc * np.minimum(np.maximum(phi, 0.0), half_pi)
    g = np.where(side, g_side, np.where(top, g_top, g_arc))
    alpha = np.minimum(np.maximum(g / quarter, 0.0), 1.0)
    alpha = np.where(odd, 1.0 - alpha, alpha)
    return np.mod((q + alpha) * half_pi, TWO_PI)


def guess_for_axis(t: np.ndarray, positions: np.ndarray, axis: np.ndarray, shape: Shape,
                   cone_model: str, source: str, point: np.ndarray | None = None) -> list[Guess]:
    """Guesses for one axis candidate; ``t`` is relative to the last sample (t[-1] = 0).
    ``point`` (3,), same frame as ``positions``: the axis line passes through it (a known
    object's); otherwise its place comes from a circle fit."""
    r0 = rotation_from_axis(axis)
    q = positions @ r0
    if point is None:
        cx, cy, rad = circle_fit_hyper(q[:, :2])
    else:
        cx, cy = (np.asarray(point, dtype=float) @ r0)[:2]
        rad = float(np.median(np.hypot(q[:, 0] - cx, q[:, 1] - cy)))
    dx, dy = q[:, 0] - cx, q[:, 1] - cy
    theta = _unwrap(np.arctan2(dy, dx))
    slope, _ = _line(t, theta)
    direction = 1 if slope >= 0 else -1
    omega = abs(slope)
    if omega == 0:
        raise ValueError("the positions do not turn about any axis")
    s = omega * t  # travelled angle, 0 at the last sample
    # Phase: robust end angle from the line fit of theta against s, evaluated at s = 0.
    _, theta_end = _line(s, theta)
    pitch, h0 = _line(s, q[:, 2])
    if shape is Shape.CYLINDER:
        return [Guess(r0, r0 @ np.array([cx, cy, h0]), direction, omega, theta_end,
                      (rad, pitch), source)]
    if shape is Shape.CONE:
        rho = np.hypot(dx, dy)
        if cone_model == "exponential":
            c, lr = _line(s, np.log(np.maximum(rho, 1e-9)))
            k, r_end = -c, math.exp(lr)
        else:  # radius linear in height: slope of rho against the height along the axis
            _, r_end = _line(s, rho)
            h = q[:, 2]
            k = _line(h, rho)[0] if np.ptp(h) > 0.05 * max(rad, 1e-9) else 0.0
            r_end = float(r_end)
        if not r_end > 0:
            r_end, k = rad, 0.0
        return [Guess(r0, r0 @ np.array([cx, cy, h0]), direction, omega, theta_end,
                      (r_end, pitch, k), source)]
    # Box: yaw from the in-plane travel headings (sides are 90 degrees apart: 4-fold mean).
    lag = max(1, len(t) // 40)
    v = q[lag:, :2] - q[:-lag, :2]
    w = np.hypot(v[:, 0], v[:, 1])
    m4 = np.sum(w * np.exp(4j * np.arctan2(v[:, 1], v[:, 0])))
    yaw = float(np.angle(m4)) / 4.0
    ry = r0 @ rot_z(yaw)
    qb = positions @ ry
    guesses = []
    centres = {
        "circle": (np.array([cx, cy, 0.0]) @ rot_z(yaw))[:2],
        "extent": 0.5 * (qb[:, :2].max(axis=0) + qb[:, :2].min(axis=0)),
    }
    for name, c in centres.items():
        ex, ey = qb[:, 0] - c[0], qb[:, 1] - c[1]
        a = max(float(np.max(np.abs(ex))), 1e-3)
        b = max(float(np.max(np.abs(ey))), 1e-3)
        rc = 0.25 * min(a, b)
        ang = _unwrap(np.arctan2(ey, ex))
        u = _unwrap(box_u_from_angle(a, b, rc, ang))
        us, _ = _line(t, u)
        om = abs(us) if us != 0 else omega
        dirn = 1 if us >= 0 else -1
        sb = om * t
        _, u_end = _line(sb, u)
        pb, hb = _line(sb, qb[:, 2])
        guesses.append(Guess(ry, ry @ np.array([c[0], c[1], hb]), dirn, om, u_end,
                             (a, b, rc / min(a, b), pb), f"{source}/{name}"))
    return guesses


def axis_candidates(t: np.ndarray, positions: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Distinct axis candidates (name, unit (3,)): velocities, position PCA, vertical."""
    cands = [("velocity", axis_from_velocities(t, positions)),
             ("pca", axis_from_positions(positions)),
             ("vertical", np.array([0.0, 0.0, 1.0]))]
    out: list[tuple[str, np.ndarray]] = []
    for name, a in cands:
        a = a / np.linalg.norm(a)
        if a[2] < 0:
            a = -a
        if all(abs(float(a @ b)) < math.cos(math.radians(3.0)) for _, b in out):
            out.append((name, a))
    return out
