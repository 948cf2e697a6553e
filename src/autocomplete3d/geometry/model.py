"""The helix model a fit adjusts: positions and their analytic Jacobian, per kind.

The parameter vector ``x`` is, in a frame ``R0`` fixed by the start: a rotation vector
perturbing ``R0`` (2 components; 3 for a box, whose yaw about the axis matters), the helix
origin in ``R0`` coordinates, phase, angular rate, then the shape parameters
(:func:`parameter_names`). Model positions are in the centred data frame, at sample
parameters ``tau`` (s, 0 at the last sample). The robust loss acts on each sample's 3D
distance by scaling its residual vector (:func:`robust_residuals`), so it works with
Levenberg-Marquardt too and the fit stays rotation-equivariant.
"""

from __future__ import annotations

import math

import numpy as np

from autocomplete3d.geometry.frames import right_jacobian, rotation_from_rotvec, wrap_angle
from autocomplete3d.geometry.helices import (
    TWO_PI,
    HelixParams,
    box_local,
    cone_local,
    cylinder_local,
    rounded_rectangle,
    rounded_rectangle_jac,
    rounded_rectangle_parts,
)
from autocomplete3d.geometry.init import Guess, box_u_from_angle
from autocomplete3d.types import Shape, parse_shape

__all__ = [
    "HelixModel",
    "box_dims",
    "local_jacobian",
    "local_points",
    "loss_weight",
    "parameter_names",
    "params_from_x",
    "robust_residuals",
    "size_of",
]

_PREFIX = {
    Shape.CYLINDER: ("rot_x_rad", "rot_y_rad"),
    Shape.CONE: ("rot_x_rad", "rot_y_rad"),
    Shape.BOX: ("rot_x_rad", "rot_y_rad", "rot_z_rad"),
}
_COMMON = ("centre_x_m", "centre_y_m", "height_m", "phase0_rad", "angular_rate_radps")
_SHAPE_NAMES = {
    Shape.CYLINDER: ("radius_m", "pitch_m_per_rad"),
    Shape.CONE: ("radius_m", "pitch_m_per_rad", "radius_slope"),
    Shape.BOX: ("half_size_a_m", "half_size_b_m", "corner_fraction", "pitch_m_per_rad"),
}


def parameter_names(shape: Shape | str, cone_model: str = "linear") -> tuple[str, ...]:
    """Names of the entries of :attr:`FitResult.x` for ``shape`` (and cone model)."""
    sh = parse_shape(shape)
    names = _PREFIX[sh] + _COMMON + _SHAPE_NAMES[sh]
    if sh is Shape.CONE and cone_model == "exponential":
        names = names[:-1] + ("taper_per_rad",)
    return names


def box_dims(sx) -> tuple[float, float, float]:
    """Half sizes ``(a, b)`` and corner radius (m) of a box's raw shape parameters ``sx``
    (``a``, ``b``, corner fraction, ...): sizes kept positive, the fraction inside [0, 1]."""
    a, b = abs(sx[0]) + 1e-9, abs(sx[1]) + 1e-9
    return a, b, min(max(sx[2], 0.0), 1.0) * min(a, b)


def local_points(shape: Shape, cone_model: str, d: int, shape_x: np.ndarray, phase: float,
                 s: np.ndarray) -> np.ndarray:
    """Points (n, 3) in the helix frame at travelled angles ``s`` (n,) rad, for raw shape
    parameters ``shape_x``, phase (rad) and direction ``d``."""
    if shape is Shape.CYLINDER:
        return cylinder_local(shape_x[0], shape_x[1], phase, d, s)
    if shape is Shape.CONE:
        return cone_local(shape_x[0], shape_x[1], shape_x[2], cone_model, phase, d, s)
    a, b, rc = box_dims(shape_x)
    return box_local(a, b, rc, shape_x[3], phase, d, s)


def local_jacobian(shape: Shape, cone_model: str, d: int, sx: np.ndarray, phase: float,
                   omega: float, tau: np.ndarray, parts: tuple | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Local points (n, 3) and their derivatives (n, 3, 2 + len(sx)) by (phase, rate, *sx);
    ``parts``: a box's :func:`rounded_rectangle_parts` at these arguments, if known."""
    s = omega * tau
    n = len(s)
    if shape is Shape.BOX:
        # Filled as (coordinate, parameter, sample) and returned as its (n, 3, nl) view:
        # contiguous rows here and in HelixModel.jac's product with the rotation.
        out3 = np.zeros((3, 2 + len(sx), n))
        a, b, rc = box_dims(sx)
        frac = min(max(sx[2], 0.0), 1.0)
        xy, dxy = rounded_rectangle_jac(a, b, rc, phase + d * s, parts)
        dt = dxy.transpose(2, 1, 0)  # (4, 2, n) by (u, a, b, rc), coordinate
        loc = np.concatenate([xy, (sx[3] * s)[:, None]], axis=-1)
        out3[:2, 0] = dt[0]
        out3[:2, 1] = d * dt[0] * tau
        out3[2, 1] = sx[3] * tau
        # rc = frac * min(a, b): it follows the smaller half size, and frac inside [0, 1].
        sa, sb = (1.0 if sx[0] >= 0 else -1.0), (1.0 if sx[1] >= 0 else -1.0)
        out3[:2, 2] = sa * (dt[1] + (frac * dt[3] if a < b else 0.0))
        out3[:2, 3] = sb * (dt[2] + (frac * dt[3] if a >= b else 0.0))
        if 0.0 < sx[2] < 1.0:
            out3[:2, 4] = min(a, b) * dt[3]
        out3[2, 5] = s
        return loc, out3.transpose(2, 0, 1)
    out = np.zeros((n, 3, 2 + len(sx)))
    r, p = sx[0], sx[1]
    th = phase + d * s
    c, sn = np.cos(th), np.sin(th)
    if shape is Shape.CYLINDER:
        rho, drho_dr, drho_ds = np.full(n, r), np.ones(n), np.zeros(n)
    elif cone_model == "exponential":
        e = np.exp(-sx[2] * s)
        rho = r * e
        drho_dr, drho_ds, drho_dk = e, -sx[2] * rho, -s * rho
    else:  # r + c p s
        rho = r + sx[2] * p * s
        drho_dr, drho_ds, drho_dk = np.ones(n), np.full(n, sx[2] * p), p * s
    loc = np.stack([rho * c, rho * sn, p * s], axis=-1)
    out[:, 0, 0], out[:, 1, 0] = -rho * sn, rho * c
    out[:, 0, 1] = (drho_ds * c - rho * d * sn) * tau
    out[:, 1, 1] = (drho_ds * sn + rho * d * c) * tau
    out[:, 2, 1] = p * tau
    out[:, 0, 2], out[:, 1, 2] = drho_dr * c, drho_dr * sn
    out[:, 2, 3] = s
    if shape is Shape.CONE and cone_model == "linear":  # the radius depends on the pitch too
        out[:, 0, 3], out[:, 1, 3] = sx[2] * s * c, sx[2] * s * sn
    if shape is Shape.CONE:
        out[:, 0, 4], out[:, 1, 4] = drho_dk * c, drho_dk * sn
    return loc, out


_NEXT1, _NEXT2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # cyclic successors of x, y, z


class HelixModel:
    """Model positions (n, 3) of one helix kind for a parameter vector ``x``, in the centred
    data frame, at sample parameters ``tau`` (n,) s; the frame ``R0`` and direction come
    from the start (:class:`~autocomplete3d.geometry.init.Guess`)."""

    def __init__(self, shape: Shape, cone_model: str, guess: Guess, tau: np.ndarray) -> None:
        self.shape, self.cone_model, self.tau = shape, cone_model, tau
        self.r0, self.d = guess.rotation, guess.direction
        self.nrot = len(_PREFIX[shape])
        # Caches keyed by the bytes of the parameters they depend on: SciPy asks for the
        # residuals and the Jacobian at one x, and the priors for the frame again.
        self._frame_key = self._tr_key = self._parts_key = None
        self._rot = self._tr = self._jr = self._parts = None

    def with_tau(self, tau: np.ndarray) -> HelixModel:
        """The same model (frame, direction) at other sample parameters ``tau`` (n,)."""
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out.tau = tau
        out._parts_key = None  # the box's cached curve belongs to the old tau
        return out

    def retimed(self, x: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """Sample parameters (n,) that put each sample level with its own angle about the
        axis of ``x``: the fitted curve's point at the data point's polar angle.

        A pilot's speed wanders, so time alone misplaces samples along the orbit and the
        geometry bends to absorb that; this removes the along-track part of the residual.
        """
        k = self.nrot + 3
        omega = float(x[k + 1])
        if abs(omega) < 1e-9:
            return self.tau
        rot, tr = self.frame(x)
        q = (xc - tr) @ rot
        ang_d = np.arctan2(q[:, 1], q[:, 0])
        if self.shape is Shape.BOX:  # in perimeter parameter; the model's is known exactly
            sx = x[k + 2:]
            a, b, rc = box_dims(sx)
            ang_d = box_u_from_angle(a, b, rc, ang_d)
            ang_m = x[k] + self.d * omega * self.tau
        else:
            loc = local_points(self.shape, self.cone_model, self.d, x[k + 2:], x[k], omega * self.tau)
            ang_m = np.arctan2(loc[:, 1], loc[:, 0])
        delta = wrap_angle(ang_d - ang_m)
        return self.tau + self.d * delta / omega

    def x0(self, g: Guess) -> np.ndarray:
        """The parameter vector of a start: no rotation from ``R0``, the guess's values."""
        c = self.r0.T @ g.translation
        return np.concatenate([np.zeros(self.nrot), c, [g.phase0_rad, g.angular_rate_radps],
                               g.shape_params])

    def frame(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``world_from_helix`` (3, 3) and the helix origin (3,) m (centred frame) of ``x``."""
        nrot = self.nrot
        key = x[: nrot].tobytes()
        if self._frame_key != key:  # fun and jac come in pairs at one x
            w = np.zeros(3)
            w[: nrot] = x[: nrot]
            self._frame_key, self._rot = key, self.r0 @ rotation_from_rotvec(w)
            self._jr = None
        key = x[nrot: nrot + 3].tobytes()
        if self._tr_key != key:
            self._tr_key, self._tr = key, self.r0 @ x[nrot: nrot + 3]
        return self._rot, self._tr

    def right_jacobian(self, x: np.ndarray) -> np.ndarray:
        """:func:`~autocomplete3d.geometry.frames.right_jacobian` of the rotation part of
        ``x`` (cached with the frame)."""
        self.frame(x)
        if self._jr is None:
            w = np.zeros(3)
            w[: self.nrot] = x[: self.nrot]
            self._jr = right_jacobian(w)
        return self._jr

    def box_parts(self, x: np.ndarray) -> tuple:
        """A box's :func:`rounded_rectangle_parts` at ``x`` (cached: fun, then jac, at one x)."""
        k = self.nrot + 3
        key = x[k:].tobytes()
        if self._parts_key != key:
            sx = x[k + 2:]
            a, b, rc = box_dims(sx)
            self._parts_key = key
            self._parts = rounded_rectangle_parts(a, b, rc, x[k] + self.d * (x[k + 1] * self.tau))
        return self._parts

    def jac(self, x: np.ndarray) -> np.ndarray:
        """Analytic Jacobian (3n, len(x)) of the flattened positions."""
        k = self.nrot + 3
        rot, _ = self.frame(x)
        parts = self.box_parts(x) if self.shape is Shape.BOX else None
        loc, dloc = local_jacobian(self.shape, self.cone_model, self.d, x[k + 2:], x[k],
                                   x[k + 1], self.tau, parts)
        n = len(loc)
        jac = np.empty((n, 3, len(x)))
        jr = self.right_jacobian(x)
        # d(R L)/dw_j = R ((J_r e_j) x L) = (R J_r e_j) x (R L), all j at once.
        ra = rot @ jr[:, : self.nrot]  # (3, nrot)
        rl = loc @ rot.T
        # All three components at once: (a x l)_i = a_{i+1} l_{i+2} - a_{i+2} l_{i+1}.
        jac[:, :, : self.nrot] = (ra[_NEXT1][None] * rl[:, _NEXT2, None]
                                  - ra[_NEXT2][None] * rl[:, _NEXT1, None])
        jac[:, :, self.nrot: k] = self.r0
        nl = dloc.shape[2]  # R @ dloc for every sample as one (3, 3) x (3, n * nl) product
        dl = dloc.transpose(1, 2, 0)  # (3, nl, n): a view, if local_jacobian filled it so
        if dl.flags.c_contiguous:  # (the product's columns in any order give the same values)
            jac[:, :, k:] = (rot @ dl.reshape(3, nl * n)).reshape(3, nl, n).transpose(2, 0, 1)
        else:
            jac[:, :, k:] = (rot @ dloc.transpose(1, 0, 2).reshape(3, n * nl)).reshape(3, n, nl).transpose(1, 0, 2)
        return jac.reshape(3 * n, len(x))

    def positions(self, x: np.ndarray) -> np.ndarray:
        """Model positions (n, 3) m at ``x``, one per sample parameter."""
        k = self.nrot + 3
        rot, tr = self.frame(x)
        s = x[k + 1] * self.tau
        if self.shape is Shape.BOX:
            xy = rounded_rectangle(0.0, 0.0, 0.0, None, self.box_parts(x))
            loc = np.concatenate([xy, (x[k + 5] * s)[:, None]], axis=-1)
            return loc @ rot.T + tr
        return local_points(self.shape, self.cone_model, self.d, x[k + 2:], x[k], s) @ rot.T + tr


def params_from_x(model: HelixModel, x: np.ndarray, origin: np.ndarray, t_ref: float
                  ) -> HelixParams:
    """The placed helix (canonical) of ``x``: ``origin`` (3,) m is the centred frame's in the
    world, ``t_ref`` (s) the time of ``tau = 0``. A negative rate or radius is turned into
    the equivalent positive one."""
    k = model.nrot + 3
    rot, tr = model.frame(x)
    phase, omega = float(x[k]), float(x[k + 1])
    sp = [float(v) for v in x[k + 2:]]
    d = model.d
    if omega < 0:  # travelling the other way: reverse s
        omega, d = -omega, -d
        if model.shape is Shape.BOX:
            sp[3] = -sp[3]
        else:
            sp[1] = -sp[1]
            if model.shape is Shape.CONE and model.cone_model == "exponential":
                sp[2] = -sp[2]
    common = dict(shape=model.shape, rotation=rot, translation=tr + origin, direction=d,
                  angular_rate_radps=omega, t_ref_s=t_ref)
    if model.shape is Shape.BOX:
        a, b, rc = box_dims(sp)
        p = HelixParams(half_sizes_m=(a, b), corner_radius_m=rc, pitch_m_per_rad=sp[3],
                        phase0_rad=float(np.mod(phase, TWO_PI)), **common)
    else:
        r = sp[0]
        if r < 0:  # a negative radius is the opposite side of the axis
            r, phase = -r, phase + math.pi
            if model.shape is Shape.CONE and model.cone_model == "linear":
                sp[2] = -sp[2]
        extra = {}
        if model.shape is Shape.CONE:
            key = "radius_slope" if model.cone_model == "linear" else "taper_per_rad"
            extra = {key: sp[2], "cone_model": model.cone_model}
        p = HelixParams(radius_m=r, pitch_m_per_rad=sp[1], phase0_rad=float(np.mod(phase, TWO_PI)),
                        **extra, **common)
    return p.canonical()


# -- robust loss per point ---------------------------------------------------------------------
def loss_weight(loss: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``w2 = rho(z) / z`` and ``d w2 / dz`` for SciPy's loss functions ``rho``, stable at 0."""
    if loss == "soft_l1":  # rho = 2 (sqrt(1 + z) - 1)
        q = np.sqrt(1.0 + z)
        return 2.0 / (1.0 + q), -1.0 / (q * (1.0 + q) ** 2)
    if loss == "huber":  # rho = z (z <= 1), 2 sqrt(z) - 1
        big = z > 1.0
        rz = np.sqrt(np.where(big, z, 1.0))
        zz = np.where(big, z, 1.0)
        return np.where(big, (2.0 * rz - 1.0) / zz, 1.0), np.where(big, (1.0 - rz) / zz**2, 0.0)
    if loss == "cauchy":  # rho = log(1 + z)
        small = z < 1e-4
        zs = np.where(small, 1.0, z)
        w2 = np.where(small, 1.0 - z / 2.0 + z * z / 3.0, np.log1p(zs) / zs)
        dw2 = np.where(small, -0.5 + 2.0 * z / 3.0, (zs / (1.0 + zs) - np.log1p(zs)) / zs**2)
        return w2, dw2
    small = z < 1e-4  # arctan: rho = arctan(z)
    zs = np.where(small, 1.0, z)
    w2 = np.where(small, 1.0 - z * z / 3.0, np.arctan(zs) / zs)
    dw2 = np.where(small, -2.0 * z / 3.0, (zs / (1.0 + zs * zs) - np.arctan(zs)) / zs**2)
    return w2, dw2


def robust_residuals(model: HelixModel, xc: np.ndarray, loss: str, f_scale: float):
    """Residuals and Jacobian whose squared norm is ``sum_i f^2 rho(d_i^2 / f^2)``.

    ``d_i`` is the 3D distance of sample i from the model, so the loss acts on whole points
    and the fit stays equivariant under rotations (SciPy's ``loss`` acts per coordinate).
    Each residual vector ``e_i`` is scaled by ``w(d_i) = sqrt(rho(z) / z)``, ``z = d^2 / f^2``.
    """
    f2 = f_scale * f_scale

    def parts(p):
        e = model.positions(p) - xc
        z = np.sum(e * e, axis=1) / f2
        w2, dw2 = loss_weight(loss, z)
        return e, np.sqrt(w2), dw2

    def fun(p):
        e, w, _ = parts(p)
        return (e * w[:, None]).ravel()

    def jac(p):
        e, w, dw2 = parts(p)
        je = model.jac(p).reshape(len(e), 3, -1)
        # d(w e) = w de + e (dw/dz)(dz/dd)(e . de)/d, with dw/dz = dw2 / (2 w), dz/dd = 2 d / f^2.
        c = dw2 / (w * f2)
        proj = np.einsum("ni,nik->nk", e, je)
        out = je * w[:, None, None] + (c[:, None] * e)[:, :, None] * proj[:, None, :]
        return out.reshape(3 * len(e), -1)

    return fun, jac


def size_of(shape: Shape, x: np.ndarray, nrot: int) -> float:
    """Orbit size (m) of a raw parameter vector: radius, or a box's mean half size."""
    j = nrot + 5  # first shape parameter: radius, or box half size a (then b)
    return float(abs(x[j]) if shape is not Shape.BOX else 0.5 * (abs(x[j]) + abs(x[j + 1])))
