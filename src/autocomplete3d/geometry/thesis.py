"""The thesis's plain fitting method (section 3.1.5), kept as the baseline.

Its equations in a helix frame given by ZYX Euler angles and a translation (eqs. 3.2, 3.4,
3.5), Levenberg-Marquardt from a PCA guess, and a parameter ``t`` fixed to the unwrapped angle
of each sample about the PCA centroid (``t = 0`` at the first sample, so one observed turn
spans ``[0, 2 pi)``). The angular rate is not fitted. Two readings were needed:

- eq. 3.5 as printed uses ``pi t / 2``, whose period in ``t`` is 4, not ``2 pi``; with ``t`` an
  angle the only consistent reading is ``t + pi/4`` (one side per quarter turn);
- the sign of the PCA normal is arbitrary; it is chosen so that ``t`` increases.

The result is converted to :class:`HelixParams` so the same completion and metrics apply:
the box becomes a sharp rectangle (corner radius 0) with its perimeter phase at the last
sample; the cone keeps the thesis's exponential radius.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from autocomplete3d.geometry.frames import euler_from_rotation, rotation_from_euler
from autocomplete3d.geometry.helices import TWO_PI, HelixParams, rounded_rectangle
from autocomplete3d.geometry.options import check_motion
from autocomplete3d.geometry.reliability import FitResult, ReliabilityConfig, finish
from autocomplete3d.types import Shape, parse_shape

_NAMES = {
    Shape.CYLINDER: ("r", "p"),
    Shape.CONE: ("r", "p", "k"),
    Shape.BOX: ("a", "b", "p"),
}


def thesis_local(shape: Shape, sp: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Thesis equations 3.2 / 3.4 / 3.5 (period 2 pi) at parameters ``t`` (n,) -> (n, 3)."""
    if shape is Shape.CYLINDER:
        r, p = sp
        return np.stack([r * np.cos(t), r * np.sin(t), p * t], axis=-1)
    if shape is Shape.CONE:
        r, p, k = sp
        rad = r * np.exp(-k * t)
        return np.stack([rad * np.cos(t), rad * np.sin(t), p * t], axis=-1)
    a, b, p = sp
    c = 4.0 / math.pi
    x = a * np.clip(c * np.arcsin(np.sin(t + math.pi / 4)), -1.0, 1.0)
    y = b * np.clip(-c * np.arcsin(np.cos(t + math.pi / 4)), -1.0, 1.0)
    return np.stack([x, y, p * t], axis=-1)


def fit_thesis(t: np.ndarray, positions: np.ndarray, shape: Shape | str,
               config: ReliabilityConfig | None = None) -> FitResult:
    """Plain thesis fit: returns a :class:`~autocomplete3d.geometry.reliability.FitResult`."""
    sh = parse_shape(shape)
    config = config or ReliabilityConfig()
    t, x = check_motion(t, positions)
    mu = x.mean(axis=0)
    xc = x - mu
    _, vecs = np.linalg.eigh(xc.T @ xc)
    r0 = np.column_stack([vecs[:, 2], vecs[:, 1], np.cross(vecs[:, 2], vecs[:, 1])])
    q = xc @ r0
    ang = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    if ang[-1] < ang[0]:  # make the angle increase: half turn about the major axis
        r0 = r0 @ np.diag([1.0, -1.0, -1.0])
        q = xc @ r0
        ang = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    tt = ang - ang[0]
    rho = float(np.mean(np.hypot(q[:, 0], q[:, 1])))
    p0 = float(np.polyfit(tt, q[:, 2], 1)[0]) if np.ptp(tt) > 0 else 0.0
    # The height offset of the thesis curve is carried by the translation: z = p t at t = 0.
    tr0 = mu + r0 @ np.array([0.0, 0.0, float(q[0, 2])])
    if sh is Shape.CYLINDER:
        sp0 = [rho, p0]
    elif sh is Shape.CONE:
        sp0 = [rho, p0, 0.0]
    else:
        sp0 = [float(np.max(np.abs(q[:, 0]))), float(np.max(np.abs(q[:, 1]))), p0]
    x0 = np.concatenate([euler_from_rotation(r0), tr0 - mu, sp0])

    def model(v: np.ndarray) -> np.ndarray:
        rot = rotation_from_euler(*v[:3])
        return thesis_local(sh, v[6:], tt) @ rot.T + v[3:6]

    def fun(v: np.ndarray) -> np.ndarray:
        return (model(v) - xc).ravel()

    r = least_squares(fun, x0, method="lm")
    rot = rotation_from_euler(*r.x[:3])
    sp = r.x[6:]
    t_end = float(tt[-1])
    p = float(sp[-1]) if sh is not Shape.CONE else float(sp[1])
    origin = mu + r.x[3:6] + rot @ np.array([0.0, 0.0, p * t_end])
    rate = t_end / float(t[-1] - t[0]) if t_end > 0 else 0.0
    common = dict(shape=sh, rotation=rot, translation=origin, pitch_m_per_rad=p, direction=1,
                  angular_rate_radps=max(rate, 0.0), t_ref_s=float(t[-1]))
    if sh is Shape.CYLINDER:
        params = HelixParams(radius_m=abs(sp[0]) or 1e-9,
                             phase0_rad=float(np.mod(t_end + (math.pi if sp[0] < 0 else 0), TWO_PI)),
                             **common)
    elif sh is Shape.CONE:
        r_end = float(sp[0] * math.exp(-sp[2] * t_end))
        params = HelixParams(radius_m=abs(r_end) or 1e-9, taper_per_rad=float(sp[2]),
                             cone_model="exponential",
                             phase0_rad=float(np.mod(t_end + (math.pi if r_end < 0 else 0), TWO_PI)),
                             **common)
    else:
        a, b = abs(float(sp[0])) or 1e-9, abs(float(sp[1])) or 1e-9
        end_xy = thesis_local(sh, np.array([a, b, 0.0]), np.array([t_end]))[0, :2]
        u = np.linspace(0.0, TWO_PI, 4097)
        d = np.sum((rounded_rectangle(a, b, 0.0, u) - end_xy) ** 2, axis=1)
        params = HelixParams(half_sizes_m=(a, b), corner_radius_m=0.0,
                             phase0_rad=float(u[int(np.argmin(d))]), **common)
    names = ("yaw_rad", "pitch_rad", "roll_rad", "tx_m", "ty_m", "tz_m") + _NAMES[sh]
    return finish(sh, params.canonical(), r.x, r.fun, r.jac, x, r.cost, r.success, r.message,
                  r.nfev, names, "lm", "linear", config)
