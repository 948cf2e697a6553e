"""The intended orbit of a task: the reference path round a primitive at a standoff.

An :class:`OrbitTask` says how a pilot means to fly round a primitive: which way
(``direction`` +1 anticlockwise about the primitive's axis, -1 clockwise), up, down or level
(``vertical``), how far from the surface (``standoff_m``), where it starts and how much height
it gains per revolution. The path is parameterised by the angle travelled ``phi`` (rad, >= 0)
about the primitive's local axis from the start:

* azimuth ``theta = start_angle_rad + direction * phi`` (local frame, from local +x);
* local height ``h = start_height_m + vertical * climb_per_rev_m * phi / (2 pi)``;
* at that height and azimuth the point lies at the horizontal (local) distance from the axis
  where the cross-section offset by the standoff is crossed:

  - cylinder: ``radius + standoff``;
  - cone: ``base_radius (1 - h / height) + standoff / cos(alpha)``, ``tan(alpha) =
    base_radius / height`` (the offset of the slanted surface measured horizontally);
  - box: the rectangle offset by the standoff (straight sides and quarter circles of radius
    ``standoff`` at the corners), crossed by the ray at ``theta``.

Positions are world frame ENU (m); the primitive's :class:`~autocomplete3d.sim.world.Pose`
maps local to world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autocomplete3d.geometry.arc import cumulative_arc_length, path_length
from autocomplete3d.geometry.frames import wrap_angle
from autocomplete3d.sim.world import Box, Cone, Cylinder, Primitive
from autocomplete3d.types import Shape

__all__ = ["OrbitTask", "random_task", "STANDOFF_RANGE_M", "MIN_ALTITUDE_M"]

#: Standoffs of random tasks, m: the thesis pilots kept a few metres from the shapes.
STANDOFF_RANGE_M = (1.5, 2.5)
#: Lowest world height above the ground a random task's path may reach, m.
MIN_ALTITUDE_M = 0.6
_TWO_PI = 2.0 * math.pi


def _finite(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class OrbitTask:
    """A planned orbit round ``primitive``.

    Parameters
    ----------
    primitive : the Cylinder, Cone or Box to fly round.
    direction : +1 anticlockwise about the primitive's axis, -1 clockwise.
    vertical : +1 climbing, 0 level, -1 descending.
    standoff_m : intended distance from the surface, m (> 0).
    start_angle_rad : local azimuth of the start about the axis, rad.
    start_height_m : local height of the start along the axis, m.
    climb_per_rev_m : height gained (or lost) per revolution, m; 0 if and only if level.
    revolutions : how many revolutions the task covers (> 0).
    """

    primitive: Primitive
    direction: int
    vertical: int
    standoff_m: float
    start_angle_rad: float
    start_height_m: float
    climb_per_rev_m: float
    revolutions: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.primitive, (Cylinder, Cone, Box)):
            raise ValueError(
                f"primitive must be a Cylinder, Cone or Box, got {type(self.primitive).__name__}"
            )
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        if self.vertical not in (1, 0, -1):
            raise ValueError(f"vertical must be +1, 0 or -1, got {self.vertical!r}")
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "vertical", int(self.vertical))
        standoff = _finite(self.standoff_m, "standoff_m")
        if standoff <= 0.0:
            raise ValueError(f"standoff_m must be > 0, got {standoff!r}")
        climb = _finite(self.climb_per_rev_m, "climb_per_rev_m")
        if climb < 0.0:
            raise ValueError(f"climb_per_rev_m must be >= 0, got {climb!r}")
        if self.vertical == 0 and climb != 0.0:
            raise ValueError(f"climb_per_rev_m must be 0 for a level task, got {climb!r}")
        if self.vertical != 0 and climb == 0.0:
            raise ValueError("climb_per_rev_m must be > 0 for a climbing or descending task")
        revs = _finite(self.revolutions, "revolutions")
        if revs <= 0.0:
            raise ValueError(f"revolutions must be > 0, got {revs!r}")
        h0 = _finite(self.start_height_m, "start_height_m")
        height = float(self.primitive.height)
        h1 = h0 + self.vertical * climb * revs
        for name, h in (("start_height_m", h0), ("end height", h1)):
            if not 0.0 <= h <= height:
                raise ValueError(
                    f"{name} {h!r} is outside the primitive's height range [0, {height}] m"
                )
        object.__setattr__(self, "standoff_m", standoff)
        object.__setattr__(self, "climb_per_rev_m", climb)
        object.__setattr__(self, "revolutions", revs)
        object.__setattr__(self, "start_height_m", h0)
        object.__setattr__(
            self, "start_angle_rad", _finite(self.start_angle_rad, "start_angle_rad")
        )

    # ------------------------------------------------------------------ properties
    @property
    def shape(self) -> Shape:
        """The primitive's class."""
        return self.primitive.kind

    @property
    def total_angle_rad(self) -> float:
        """Angle the whole task covers, rad (``2 pi revolutions``)."""
        return _TWO_PI * self.revolutions

    @property
    def end_height_m(self) -> float:
        """Local height at the end of the task, m."""
        return self.height_at(self.total_angle_rad)

    # ------------------------------------------------------------------ geometry
    def height_at(self, phi) -> np.ndarray | float:
        """Local height (m) after travelling ``phi`` rad."""
        return self.start_height_m + self.vertical * self.climb_per_rev_m * np.asarray(
            phi, dtype=float
        ) / _TWO_PI

    def azimuth_at(self, phi) -> np.ndarray | float:
        """Local azimuth (rad) after travelling ``phi`` rad."""
        return self.start_angle_rad + self.direction * np.asarray(phi, dtype=float)

    def local_point(self, phi, standoff_m=None, height_offset_m=0.0) -> np.ndarray:
        """Local-frame points (n, 3) m of the path at travelled angles ``phi`` (n,) rad.

        ``standoff_m`` (scalar or (n,)) replaces the task's standoff and ``height_offset_m``
        shifts the height: a pilot's wandering intention uses them.
        """
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        if phi.ndim != 1 or not np.all(np.isfinite(phi)):
            raise ValueError("phi must be a finite scalar or 1-D array of angles in rad")
        s = self.standoff_m if standoff_m is None else np.asarray(standoff_m, dtype=float)
        if np.any(np.asarray(s) <= 0.0):
            raise ValueError(f"standoff_m must be > 0, got {standoff_m!r}")
        theta = self.azimuth_at(phi)
        h = self.height_at(phi) + np.asarray(height_offset_m, dtype=float)
        c, sn = np.cos(theta), np.sin(theta)
        rho = self._radial(theta, h, s)
        return np.stack([rho * c, rho * sn, h], axis=1)

    def _radial(self, theta: np.ndarray, h: np.ndarray, s) -> np.ndarray:
        """Horizontal local distance (m) of the offset cross-section at azimuth ``theta``."""
        p = self.primitive
        if isinstance(p, Cylinder):
            return p.radius + s + 0.0 * theta
        if isinstance(p, Cone):
            cos_alpha = p.height / math.hypot(p.base_radius, p.height)
            r = p.base_radius * np.clip(1.0 - h / p.height, 0.0, None)
            return r + s / cos_alpha + 0.0 * theta
        # Box: the ray from the axis crosses the rectangle offset by s.
        a, b = 0.5 * p.size_x, 0.5 * p.size_y
        c, sn = np.abs(np.cos(theta)), np.abs(np.sin(theta))
        s = np.broadcast_to(np.asarray(s, dtype=float), theta.shape)
        with np.errstate(divide="ignore"):
            tx = np.where(c > 1e-12, (a + s) / np.maximum(c, 1e-300), np.inf)
            ty = np.where(sn > 1e-12, (b + s) / np.maximum(sn, 1e-300), np.inf)
        t = np.minimum(tx, ty)
        corner = (t * c > a) & (t * sn > b)
        uc = c * a + sn * b
        t_corner = uc + np.sqrt(np.maximum(uc * uc - (a * a + b * b) + s * s, 0.0))
        return np.where(corner, t_corner, t)

    def local_point_scalar(
        self, phi: float, standoff_m: float, height_offset_m: float = 0.0
    ) -> tuple[float, float, float]:
        """:meth:`local_point` of one angle with plain floats (the pilots' fast path)."""
        theta = self.start_angle_rad + self.direction * phi
        h = (self.start_height_m + self.vertical * self.climb_per_rev_m * phi / _TWO_PI
             + height_offset_m)
        c, sn = math.cos(theta), math.sin(theta)
        p, st = self.primitive, standoff_m
        if isinstance(p, Cylinder):
            rho = p.radius + st
        elif isinstance(p, Cone):
            cos_alpha = p.height / math.hypot(p.base_radius, p.height)
            rho = p.base_radius * max(1.0 - h / p.height, 0.0) + st / cos_alpha
        else:
            a, b = 0.5 * p.size_x, 0.5 * p.size_y
            ac, asn = abs(c), abs(sn)
            tx = (a + st) / ac if ac > 1e-12 else math.inf
            ty = (b + st) / asn if asn > 1e-12 else math.inf
            rho = min(tx, ty)
            if rho * ac > a and rho * asn > b:
                uc = ac * a + asn * b
                rho = uc + math.sqrt(max(uc * uc - (a * a + b * b) + st * st, 0.0))
        return rho * c, rho * sn, h

    def intended_point(self, phi: float) -> np.ndarray:
        """World point (3,) m of the intended path after travelling ``phi`` rad."""
        return self.intended_path(np.array([float(phi)]))[0]

    def intended_path(self, angles) -> np.ndarray:
        """World points (n, 3) m of the intended path at travelled angles ``angles`` (n,) rad."""
        return self.primitive.pose.world_from_local(self.local_point(angles))

    def tangent(self, phi, standoff_m=None, height_offset_m=0.0) -> np.ndarray:
        """Unit world tangents (n, 3) of the path at ``phi`` (n,) rad, in the travel sense."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        d = 1e-4
        fwd = self.local_point(phi + d, standoff_m, height_offset_m)
        back = self.local_point(phi - d, standoff_m, height_offset_m)
        t = (fwd - back) @ self.primitive.pose.rotation.T
        return t / np.linalg.norm(t, axis=1, keepdims=True)

    def sample_path(self, spacing_m: float = 0.1) -> np.ndarray:
        """The whole intended path (m, 3) m, evenly spaced at most ``spacing_m`` m apart."""
        spacing = _finite(spacing_m, "spacing_m")
        if spacing <= 0.0:
            raise ValueError(f"spacing_m must be > 0, got {spacing_m!r}")
        n_dense = 4000 * max(1, math.ceil(self.revolutions))
        dense_phi = np.linspace(0.0, self.total_angle_rad, n_dense)
        dense = self.intended_path(dense_phi)
        s = cumulative_arc_length(dense)
        n = max(2, math.ceil(s[-1] / spacing) + 1)
        targets = np.linspace(0.0, s[-1], n)
        phi = np.interp(targets, s, dense_phi)
        return self.intended_path(phi)

    def path_length_m(self) -> float:
        """Arc length of the whole intended path, m."""
        phi = np.linspace(0.0, self.total_angle_rad, 20000)
        return path_length(self.intended_path(phi))

    def orbit_angle(self, points) -> np.ndarray:
        """Angle travelled (n,) rad about the axis from the start for world points (n, 3).

        Unwrapped along the sequence and signed by ``direction`` so that it increases as the
        task is flown; the first point is measured from ``start_angle_rad`` (within +-pi).
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
        local = self.primitive.pose.local_from_world(pts)
        theta = np.arctan2(local[:, 1], local[:, 0])
        rel = self.direction * (theta - self.start_angle_rad)
        if rel.size == 0:
            return rel
        rel[:1] = wrap_angle(rel[:1])
        return np.unwrap(rel)

    def mean_axis_distance_m(self, points) -> float:
        """Mean distance (m) of world points (n, 3) from the primitive's axis: the radius
        the completion error is measured against."""
        local = self.primitive.pose.local_from_world(np.asarray(points, dtype=float))
        return float(np.mean(np.hypot(local[:, 0], local[:, 1])))

    def local_height(self, points) -> np.ndarray:
        """Height along the axis (n,) m of world points (n, 3)."""
        return self.primitive.pose.local_from_world(np.asarray(points, dtype=float))[:, 2]


def random_task(
    rng: np.random.Generator | int,
    primitive: Primitive,
    *,
    revolutions: float = 1.0,
    standoff_range_m: tuple[float, float] = STANDOFF_RANGE_M,
    direction: int | None = None,
    vertical: int | None = None,
    ground_z: float = 0.0,
    min_altitude_m: float = MIN_ALTITUDE_M,
) -> OrbitTask:
    """A random task round ``primitive`` like the thesis's: either way round, climbing,
    level or descending, a standoff in ``standoff_range_m`` (m).

    Round a cone the task always climbs or descends: an orbit at constant height round a
    cone is a plain circle, the same motion as a level orbit round a cylinder, and no
    recogniser can tell the two apart; the motion "around a cone" is the conical helix
    (eq. 3.4), whose radius follows the surface as the height changes. Passing
    ``vertical=0`` explicitly still gives a level cone orbit.

    The heights stay within 10-90 % of the primitive's height (10-75 % for a cone, whose
    top is too narrow to orbit) and the whole path at least ``min_altitude_m`` above
    ``ground_z``; a climb covers 30-80 % of that range over the task. Raises ``ValueError``
    if the primitive is placed so low that no height keeps the path above the ground.
    """
    gen = np.random.default_rng(rng)
    lo_s, hi_s = (float(v) for v in standoff_range_m)
    if not 0.0 < lo_s <= hi_s:
        raise ValueError(f"standoff_range_m must satisfy 0 < low <= high, got {standoff_range_m}")
    revs = _finite(revolutions, "revolutions")
    if revs <= 0.0:
        raise ValueError(f"revolutions must be > 0, got {revolutions!r}")
    d = int(gen.choice([1, -1])) if direction is None else direction
    if vertical is not None:
        v = vertical
    elif primitive.kind is Shape.CONE:
        v = int(gen.choice([1, -1]))
    else:
        v = int(gen.choice([1, 0, -1]))
    standoff = float(gen.uniform(lo_s, hi_s))
    start_angle = float(gen.uniform(-math.pi, math.pi))
    height = float(primitive.height)
    top = 0.75 if primitive.kind is Shape.CONE else 0.9
    lo_h, hi_h = 0.1 * height, top * height
    # Raise the low end until the lowest point of a level orbit there clears the ground.
    probe = OrbitTask(primitive, d, 0, standoff, start_angle, lo_h, 0.0, 1.0)
    for _ in range(60):
        z_min = float(probe.intended_path(np.linspace(0.0, _TWO_PI, 181))[:, 2].min())
        if z_min >= ground_z + min_altitude_m:
            break
        lo_h = min(hi_h, lo_h + max(0.05, ground_z + min_altitude_m - z_min))
        probe = OrbitTask(primitive, d, 0, standoff, start_angle, lo_h, 0.0, 1.0)
    else:
        raise ValueError("primitive sits too low: no orbit height clears the ground")
    if z_min < ground_z + min_altitude_m:
        raise ValueError("primitive sits too low: no orbit height clears the ground")
    span = hi_h - lo_h
    u_start = float(gen.uniform())
    u_climb = float(gen.uniform(0.3, 0.8))
    if v == 0 or span <= 1e-6:
        return OrbitTask(primitive, d, 0, standoff, start_angle, lo_h + u_start * span, 0.0,
                         revs)
    climb_total = u_climb * span
    free = span - climb_total
    start = lo_h + u_start * free if v > 0 else hi_h - u_start * free
    return OrbitTask(primitive, d, v, standoff, start_angle, start, climb_total / revs, revs)
