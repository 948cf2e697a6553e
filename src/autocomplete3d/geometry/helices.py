"""Parametric helices placed in the world: cylindrical, conical and rectangular.

All three kinds are written in a *helix frame* (z along the orbit axis) as functions of the
**travelled angle** ``s`` (rad): ``s = 0`` is a reference point on the orbit and ``s`` grows
in the direction of travel, whichever way the vehicle turns. In the helix frame

- cylinder (thesis eq. 3.2): ``(r cos th, r sin th, p s)`` with ``th = phase0 + direction * s``;
- cone (eq. 3.4 placed and generalised): radius linear in height, ``r = r0 + c z`` with
  ``c = radius_slope`` (dr/dz, ``cone_model="linear"``: the path at a constant standoff from a
  cone's surface; a level orbit keeps its radius) or ``r0 exp(-k s)`` with
  ``k = taper_per_rad`` (``"exponential"``, the thesis's model, shrinking with travel);
- box (eq. 3.5 generalised): a rectangle of half sizes ``a`` (helix x) and ``b`` (helix y) with
  corners rounded to ``corner_radius_m`` (0 = the thesis's sharp rectangle; a vehicle keeping a
  standoff ``d`` from a box's faces flies exactly such a rectangle with corner radius ``d``).
  Its angle parameter is the *perimeter fraction* times 2 pi (constant speed = constant rate);
  ``th = phase0 + direction * s`` is that parameter, 0 at the middle of the +x side.

Height is ``p s`` for every kind: ``pitch_m_per_rad`` is the signed climb along the helix +z
per radian travelled (climb per revolution ``2 pi p``). ``direction`` is +1 for travel
anticlockwise about helix +z, -1 clockwise. ``rotation`` (3, 3) is ``world_from_helix`` and
``translation`` (3,) the world position of the helix origin (the axis point level with
``s = 0``). Time enters only through ``s(t) = angular_rate_radps * (t - t_ref_s)``.
Canonical form (:meth:`HelixParams.canonical`): helix +z has a non-negative world z component.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from autocomplete3d.geometry.arc import cumulative_arc_length, path_length
from autocomplete3d.geometry.frames import check_rotation
from autocomplete3d.types import Shape, parse_shape

CONE_MODELS = ("linear", "exponential")
TWO_PI = 2.0 * math.pi


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class HelixParams:
    """A placed helix of any kind; fields not used by ``shape`` stay at 0.

    Parameters
    ----------
    shape : Shape
    rotation : (3, 3) world_from_helix.  translation : (3,) m, helix origin in the world.
    radius_m : cylinder radius, cone radius at ``s = 0`` (m).
    pitch_m_per_rad : signed climb along helix +z per rad travelled (m/rad).
    radius_slope : linear cone ``dr/dz`` along helix +z (m/m; negative narrows upward).
    taper_per_rad : exponential cone ``k`` (1/rad; positive shrinks as it travels).
    cone_model : ``"linear"`` or ``"exponential"``.
    half_sizes_m : box half sizes ``(a, b)`` along helix x and y (m).
    corner_radius_m : box corner radius, ``0 <= rc <= min(a, b)`` (m).
    phase0_rad : angle parameter at ``s = 0`` (rad).
    direction : +1 anticlockwise about helix +z, -1 clockwise.
    angular_rate_radps : ``ds/dt`` (rad/s, >= 0).  t_ref_s : time at ``s = 0`` (s).
    """

    shape: Shape
    rotation: np.ndarray
    translation: np.ndarray
    radius_m: float = 0.0
    pitch_m_per_rad: float = 0.0
    radius_slope: float = 0.0
    taper_per_rad: float = 0.0
    cone_model: str = "linear"
    half_sizes_m: tuple[float, float] = (0.0, 0.0)
    corner_radius_m: float = 0.0
    phase0_rad: float = 0.0
    direction: int = 1
    angular_rate_radps: float = 0.0
    t_ref_s: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "shape", parse_shape(self.shape))
        rot = check_rotation(self.rotation, "rotation").copy()
        rot.flags.writeable = False
        set_(self, "rotation", rot)
        tr = np.asarray(self.translation, dtype=float).copy()
        if tr.shape != (3,) or not np.all(np.isfinite(tr)):
            raise ValueError(f"translation must be a finite (3,) vector, got {self.translation!r}")
        tr.flags.writeable = False
        set_(self, "translation", tr)
        for name in ("radius_m", "pitch_m_per_rad", "radius_slope", "taper_per_rad", "corner_radius_m",
                     "phase0_rad", "angular_rate_radps", "t_ref_s"):
            set_(self, name, _finite(name, getattr(self, name)))
        hs = tuple(_finite("half_sizes_m", v) for v in self.half_sizes_m)
        if len(hs) != 2:
            raise ValueError(f"half_sizes_m must be (a, b), got {self.half_sizes_m!r}")
        set_(self, "half_sizes_m", hs)
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        set_(self, "direction", int(self.direction))
        if self.angular_rate_radps < 0:
            raise ValueError(f"angular_rate_radps must be >= 0, got {self.angular_rate_radps}")
        if self.cone_model not in CONE_MODELS:
            raise ValueError(f"cone_model must be one of {CONE_MODELS}, got {self.cone_model!r}")
        if self.shape in (Shape.CYLINDER, Shape.CONE) and not self.radius_m > 0:
            raise ValueError(f"radius_m must be > 0 for a {self.shape.value}, got {self.radius_m}")
        if self.shape is Shape.BOX:
            a, b = hs
            if not (a > 0 and b > 0):
                raise ValueError(f"half_sizes_m must both be > 0 for a box, got {hs}")
            if not 0 <= self.corner_radius_m <= min(a, b) * (1 + 1e-9):
                raise ValueError(
                    f"corner_radius_m must be in [0, min(a, b)] = [0, {min(a, b):g}], "
                    f"got {self.corner_radius_m}"
                )

    # -- geometry -------------------------------------------------------------------------
    @property
    def axis(self) -> np.ndarray:
        """Unit helix +z axis in the world (3,)."""
        return self.rotation[:, 2].copy()

    @property
    def climb_per_rev_m(self) -> float:
        """Signed climb along the axis per revolution travelled (m)."""
        return TWO_PI * self.pitch_m_per_rad

    @property
    def size_m(self) -> float:
        """Typical orbit radius (m): ``radius_m``, or for a box the mean half size."""
        if self.shape is Shape.BOX:
            return 0.5 * (self.half_sizes_m[0] + self.half_sizes_m[1])
        return self.radius_m

    def shape_dict(self) -> dict[str, float | int | str]:
        """The parameters of this kind (not rotation/translation) as JSON-ready values."""
        out: dict[str, float | int | str] = {}
        if self.shape is Shape.BOX:
            out.update(half_size_a_m=self.half_sizes_m[0], half_size_b_m=self.half_sizes_m[1],
                       corner_radius_m=self.corner_radius_m)
        else:
            out["radius_m"] = self.radius_m
        if self.shape is Shape.CONE:
            out["cone_model"] = self.cone_model
            if self.cone_model == "linear":
                out["radius_slope"] = self.radius_slope
            else:
                out["taper_per_rad"] = self.taper_per_rad
        out.update(pitch_m_per_rad=self.pitch_m_per_rad, climb_per_rev_m=self.climb_per_rev_m,
                   phase0_rad=self.phase0_rad, direction=self.direction,
                   angular_rate_radps=self.angular_rate_radps, t_ref_s=self.t_ref_s)
        return out

    @property
    def cone_taper(self) -> float:
        """The taper parameter of ``cone_model``: ``radius_slope`` or ``taper_per_rad``."""
        return self.radius_slope if self.cone_model == "linear" else self.taper_per_rad

    def local_points(self, s: np.ndarray) -> np.ndarray:
        """Points (n, 3) in the helix frame at travelled angles ``s`` (n,) rad."""
        s = np.asarray(s, dtype=float)
        if self.shape is Shape.CYLINDER:
            return cylinder_local(self.radius_m, self.pitch_m_per_rad, self.phase0_rad,
                                  self.direction, s)
        if self.shape is Shape.CONE:
            return cone_local(self.radius_m, self.pitch_m_per_rad, self.cone_taper,
                              self.cone_model, self.phase0_rad, self.direction, s, clamp=True)
        a, b = self.half_sizes_m
        return box_local(a, b, self.corner_radius_m, self.pitch_m_per_rad, self.phase0_rad,
                         self.direction, s)

    def points(self, s: np.ndarray) -> np.ndarray:
        """World points (n, 3) m at travelled angles ``s`` (n,) rad."""
        return self.local_points(s) @ self.rotation.T + self.translation

    def s_at(self, t: np.ndarray) -> np.ndarray:
        """Travelled angle (n,) rad at times ``t`` (n,) s."""
        return self.angular_rate_radps * (np.asarray(t, dtype=float) - self.t_ref_s)

    def positions_at(self, t: np.ndarray) -> np.ndarray:
        """World positions (n, 3) m at times ``t`` (n,) s."""
        return self.points(self.s_at(t))

    def canonical(self) -> HelixParams:
        """The same curve with helix +z pointing up (world z component >= 0) and, for a box,
        helix x along the longer side (``a >= b``)."""
        out = self
        if self.shape is Shape.BOX and self.half_sizes_m[0] < self.half_sizes_m[1]:
            # Quarter turn about helix z: the +y side's middle (u = pi/2) becomes u' = 0.
            quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
            out = replace(self, rotation=self.rotation @ quarter,
                          half_sizes_m=(self.half_sizes_m[1], self.half_sizes_m[0]),
                          phase0_rad=self.phase0_rad - 0.5 * math.pi)
        z = out.rotation[:, 2]
        flip = z[2] < -1e-12 or (abs(z[2]) <= 1e-12 and (z[1] < 0 or (z[1] == 0 and z[0] < 0)))
        if not flip:
            return out
        # Half turn about helix x: (x, y, z) -> (x, -y, -z); th -> -th, height -> -height.
        rot = out.rotation @ np.diag([1.0, -1.0, -1.0])
        return replace(out, rotation=rot, direction=-out.direction,
                       pitch_m_per_rad=-out.pitch_m_per_rad, phase0_rad=-out.phase0_rad,
                       radius_slope=-out.radius_slope)


# -- local curves (vectorised; used by the fitters with raw parameter values) ------------------
def cylinder_local(r: float, p: float, phase: float, d: float, s: np.ndarray) -> np.ndarray:
    """Cylindrical helix (n, 3) in the helix frame."""
    th = phase + d * s
    return np.stack([r * np.cos(th), r * np.sin(th), p * s], axis=-1)


def cone_radius(r0: float, p: float, k: float, model: str, s: np.ndarray,
                clamp: bool = False) -> np.ndarray:
    """Cone radius (n,) m at travelled angles ``s``: ``r0 + k p s`` (linear, ``k = dr/dz``) or
    ``r0 exp(-k s)``; ``clamp`` stops a linear cone at its apex."""
    if model == "exponential":
        return r0 * np.exp(-k * s)
    rad = r0 + k * p * s
    return np.maximum(rad, 0.0) if clamp else rad


def cone_local(r0: float, p: float, k: float, model: str, phase: float, d: float,
               s: np.ndarray, clamp: bool = False) -> np.ndarray:
    """Conical helix (n, 3) in the helix frame."""
    th = phase + d * s
    rad = cone_radius(r0, p, k, model, s, clamp)
    return np.stack([rad * np.cos(th), rad * np.sin(th), p * s], axis=-1)


_QUADRANT_SX = np.array([1.0, -1.0, -1.0, 1.0])
_QUADRANT_SY = np.array([1.0, 1.0, -1.0, -1.0])
_QUADRANT_SXY = np.stack([_QUADRANT_SX, _QUADRANT_SY], axis=1)  # (4, 2) signs of x and y


def _first_quadrant(a: float, b: float, rc: float, u: np.ndarray):
    """Shared part of the rounded rectangle: quadrant index, mirrored fraction ``beta`` of
    the quarter perimeter, corner angle ``phi``, the first-quadrant point and the point
    (n, 2) itself (the first-quadrant one with the quadrant's signs).

    With ``phi`` clipped to ``[0, pi/2]`` the corner formulas hold along the whole quarter
    (``phi = 0`` on the side, ``pi/2`` on the top), so no branch per segment is needed.
    """
    rc = min(max(rc, 0.0), a, b)
    l1, l2 = b - rc, 0.5 * math.pi * rc  # first quadrant: side, arc, then the top half
    quarter = a + b + (0.5 * math.pi - 2.0) * rc
    ell = np.mod(u, TWO_PI) * (4.0 / TWO_PI)  # quarters travelled, in [0, 4)
    qi = np.minimum(ell.astype(np.int64), 3)
    alpha = ell - qi
    odd = (qi & 1).astype(bool)
    beta = np.where(odd, 1.0 - alpha, alpha)
    g = beta * quarter  # distance along the quarter from the +x side's middle
    g1 = g - l1
    # np.clip's value through minimum/maximum, which cost less per call
    phi = np.minimum(np.maximum(g1 * (1.0 / max(rc, 1e-12)), 0.0), 0.5 * math.pi)
    c, s = np.cos(phi), np.sin(phi)
    px = (a - rc) + rc * c - np.maximum(g1 - l2, 0.0)
    py = (b - rc) + rc * s + np.minimum(g1, 0.0)
    sxy = _QUADRANT_SXY[qi]
    return rc, quarter, qi, odd, beta, phi, c, s, px, py, sxy, sxy * np.stack([px, py], axis=-1)


def rounded_rectangle_parts(a: float, b: float, rc: float, u: np.ndarray) -> tuple:
    """The intermediate values (an opaque tuple) that :func:`rounded_rectangle` and
    :func:`rounded_rectangle_jac` share at angle parameters ``u`` (n,) rad: a fitter that
    needs the points and then the Jacobian at one parameter vector computes them once."""
    return _first_quadrant(a, b, rc, np.asarray(u, dtype=float))


def rounded_rectangle(a: float, b: float, rc: float, u: np.ndarray, parts: tuple | None = None
                      ) -> np.ndarray:
    """Points (n, 2) on a rounded rectangle at angle parameters ``u`` (n,) rad.

    ``u`` is 2 pi times the perimeter fraction, anticlockwise from the middle of the +x side.
    ``parts``: :func:`rounded_rectangle_parts` of the same arguments, if already computed.
    """
    if parts is None:
        parts = _first_quadrant(a, b, rc, np.asarray(u, dtype=float))
    return parts[-1].copy()


def rounded_rectangle_jac(a: float, b: float, rc: float, u: np.ndarray,
                          parts: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 2) of :func:`rounded_rectangle` and their analytic derivatives (n, 2, 4) by
    ``(u, a, b, rc)``, for the box fit's Jacobian.

    In a quadrant the point sits at the fixed fraction ``beta`` of the quarter perimeter
    ``Q = a + b + (pi/2 - 2) rc``, so ``dP/dtheta = dP/dtheta|_g + T beta dQ/dtheta`` with
    ``T = (-sin phi, cos phi)`` the unit tangent of the first-quadrant path. ``rc`` must lie
    in ``[0, min(a, b)]``. ``parts`` as for :func:`rounded_rectangle`.
    """
    if parts is None:
        parts = _first_quadrant(a, b, rc, np.asarray(u, dtype=float))
    rc, quarter, qi, odd, beta, phi, c, s, px, py, sxy, xy = parts
    n = len(px)
    dt = np.empty((4, 2, n))  # filled by rows (contiguous), returned as its (n, 2, 4) view
    d = dt.transpose(2, 1, 0)
    w = 1.0 - phi
    sb, cb = s * beta, c * beta
    # At fixed g (the corner formulas, valid on the side and top too through the clip):
    # d/da = (1, 0), d/db = (s, 1 - c), d/drc = (c - 1 - (1 - phi) s, s - 1 + (1 - phi) c);
    # plus the tangent times beta dQ/dtheta, dQ = (1, 1, pi/2 - 2) for (a, b, rc).
    d[:, 0, 1] = 1.0 - sb
    d[:, 1, 1] = cb
    d[:, 0, 2] = s - sb
    d[:, 1, 2] = 1.0 - c + cb
    k = 0.5 * math.pi - 2.0
    d[:, 0, 3] = c - 1.0 - w * s - sb * k
    d[:, 1, 3] = s - 1.0 + w * c + cb * k
    # u moves g by +-4Q/2pi (down the quadrant's mirrored half when odd).
    gu = np.where(odd, -1.0, 1.0) * (4.0 * quarter / TWO_PI)
    d[:, 0, 0] = -s * gu
    d[:, 1, 0] = c * gu
    dt *= sxy.T  # the quadrant's signs
    return xy.copy(), d


def rounded_rectangle_perimeter(a: float, b: float, rc: float) -> float:
    """Perimeter (m) of the rounded rectangle."""
    rc = min(max(rc, 0.0), a, b)
    return 4.0 * (a - rc) + 4.0 * (b - rc) + TWO_PI * rc


def box_local(a: float, b: float, rc: float, p: float, phase: float, d: float,
              s: np.ndarray) -> np.ndarray:
    """Rectangular helix with rounded corners (n, 3) in the helix frame."""
    xy = rounded_rectangle(a, b, rc, phase + d * s)
    return np.concatenate([xy, (p * s)[..., None]], axis=-1)


# -- sampling -----------------------------------------------------------------------------------
def points_from_helix(params: HelixParams, s: np.ndarray) -> np.ndarray:
    """World points (n, 3) m of ``params`` at travelled angles ``s`` (n,) rad."""
    s = np.asarray(s, dtype=float)
    if s.ndim != 1 or not np.all(np.isfinite(s)):
        raise ValueError("s must be a finite 1-D array of travelled angles (rad)")
    return params.points(s)


def resample_polyline(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points (m, 3) evenly spaced along a polyline (n, 3), consecutive gaps <= ``spacing_m``.

    Keeps both end points. The gaps are measured along the polyline, so chords are shorter.
    """
    pts = np.asarray(points, dtype=float)
    if not spacing_m > 0 or not math.isfinite(spacing_m):
        raise ValueError(f"spacing_m must be a positive finite length, got {spacing_m!r}")
    cum = cumulative_arc_length(pts)
    total = float(cum[-1])
    if total == 0.0:
        return pts[:1].copy()
    n = int(math.ceil(total / spacing_m - 1e-9)) + 1
    target = np.linspace(0.0, total, n)
    return np.stack([np.interp(target, cum, pts[:, j]) for j in range(3)], axis=-1)


def sample_by_arc_length(params: HelixParams, s0: float, s1: float, spacing_m: float) -> np.ndarray:
    """World points (m, 3) from ``s0`` to ``s1`` (rad, ``s1 > s0``) at arc spacing <= ``spacing_m``."""
    if not (math.isfinite(s0) and math.isfinite(s1)) or s1 <= s0:
        raise ValueError(f"need finite s0 < s1, got s0={s0!r}, s1={s1!r}")
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be > 0, got {spacing_m!r}")
    coarse = params.points(np.linspace(s0, s1, 257))
    length = path_length(coarse)
    n_dense = int(min(max(8 * length / spacing_m, 256), 2_000_000)) + 1
    dense = params.points(np.linspace(s0, s1, n_dense))
    return resample_polyline(dense, spacing_m)


def random_helix(
    rng: np.random.Generator,
    shape: Shape | str,
    *,
    cone_model: str = "linear",
    tilt: bool = True,
    t_ref_s: float = 0.0,
) -> HelixParams:
    """A random plausible orbit of kind ``shape`` (radius 2-8 m, climb -2..2 m per rev,
    rate 0.15-0.6 rad/s, either direction); tilted uniformly at random when ``tilt``, else
    with a vertical axis. Seeded through ``rng``."""
    from autocomplete3d.geometry.frames import random_rotation

    sh = parse_shape(shape)
    rot = random_rotation(rng) if tilt else np.eye(3)
    kw: dict = dict(
        shape=sh, rotation=rot, translation=rng.uniform(-20, 20, 3),
        pitch_m_per_rad=float(rng.uniform(-2, 2)) / TWO_PI, phase0_rad=float(rng.uniform(0, TWO_PI)),
        direction=int(rng.choice([-1, 1])), angular_rate_radps=float(rng.uniform(0.15, 0.6)),
        t_ref_s=t_ref_s,
    )
    if sh is Shape.CYLINDER:
        kw["radius_m"] = float(rng.uniform(2, 8))
    elif sh is Shape.CONE:
        kw.update(radius_m=float(rng.uniform(3, 8)), cone_model=cone_model,
                  taper_per_rad=float(rng.uniform(0.01, 0.05)),
                  radius_slope=float(rng.choice([-1, 1]) * rng.uniform(0.1, 0.8)))
    else:
        a, b = rng.uniform(2, 8, 2)
        kw.update(half_sizes_m=(float(a), float(b)),
                  corner_radius_m=float(rng.uniform(0.1, 0.6) * min(a, b)))
    return HelixParams(**kw)
