"""Solid obstacle primitives placed by a pose, and their exact distances.

Every primitive is described in a local frame with its base centred at the origin on
``z = 0`` and its axis along local ``+z``; a :class:`Pose` (``world_from_local``) places it
anywhere, tilted or not. Distances are exact signed distances to the solid (negative inside),
vectorised over ``(n, 3)`` points in metres, world frame ENU. These are what any world model
gives the online pipeline (safety checks, the assistant); the simulator's scenes are built
from them.

Cylinders and cones are solids of revolution, so their distances are computed in the
meridian half-plane ``(rho, z)``, ``rho >= 0``, where their surface is a polyline: for the
capped cylinder the base, side and top segments, for the cone the base and slant segments.
The closest point of that polyline, lifted back to 3D along the point's own azimuth, is the
closest surface point, for points inside as well as outside.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from autocomplete3d.geometry.frames import check_rotation, check_vector3, rot_z
from autocomplete3d.types import Shape, parse_shape, read_only

__all__ = [
    "Pose",
    "Cylinder",
    "Cone",
    "Box",
    "Primitive",
    "PRIMITIVE_TYPES",
    "primitive_from_dict",
]


# ----------------------------------------------------------------------------- helpers
def _as_points(points: Any, name: str = "points") -> tuple[np.ndarray, bool]:
    """Return ``points`` as a finite float ``(n, 3)`` array and whether a single ``(3,)`` was given."""
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric with shape (3,) or (n, 3)") from None
    single = arr.shape == (3,)
    if single:
        arr = arr[None, :]
    elif arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (n, 3); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr, single


def _finite_float(value: Any, name: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number; got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number; got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite; got {value!r}")
    return out


def _positive(value: Any, name: str) -> float:
    out = _finite_float(value, name)
    if out <= 0.0:
        raise ValueError(f"{name} must be positive; got {value!r}")
    return out


def _margin(margin: Any) -> float:
    out = _finite_float(margin, "margin")
    if out < 0.0:
        raise ValueError(f"margin must be non-negative; got {margin!r}")
    return out


def _as_rng(rng: Any) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise ValueError(f"rng must be a numpy.random.Generator or an int seed; got {rng!r}")


def _require_keys(d: Any, keys: Sequence[str], what: str) -> None:
    if not isinstance(d, dict):
        raise ValueError(f"{what} must be a dict; got {type(d).__name__}")
    missing = [k for k in keys if k not in d]
    if missing:
        raise ValueError(f"{what} is missing key(s) {missing}")


# -------------------------------------------------------------------------------- pose
@dataclass(frozen=True, eq=False)
class Pose:
    """Rigid transform ``world_from_local``: ``x_world = rotation @ x_local + position``.

    Parameters
    ----------
    position : (3,) array, m, world frame.
    rotation : (3, 3) rotation matrix world_from_local (orthonormal, det +1).
    """

    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        pos = check_vector3(self.position, "position")
        try:
            rot = np.array(self.rotation, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("rotation must be a numeric (3, 3) matrix") from None
        rot = check_rotation(rot, "rotation")
        object.__setattr__(self, "position", read_only(pos))
        object.__setattr__(self, "rotation", read_only(rot))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(
            np.array_equal(self.position, other.position)
            and np.array_equal(self.rotation, other.rotation)
        )

    def __hash__(self) -> int:
        # tolist() so that 0.0 and -0.0 (equal arrays) hash alike.
        return hash((tuple(self.position.tolist()), tuple(self.rotation.ravel().tolist())))

    @staticmethod
    def identity() -> Pose:
        """The identity pose (local frame = world frame)."""
        return Pose(np.zeros(3), np.eye(3))

    @staticmethod
    def from_axis(position: Any, axis: Any) -> Pose:
        """Pose at ``position`` whose local ``+z`` maps to ``axis`` by the minimal rotation.

        ``axis`` (3,) need not be unit length but must be non-zero.
        """
        a = check_vector3(axis, "axis")
        norm = float(np.linalg.norm(a))
        if norm < 1e-12:
            raise ValueError("axis must be a non-zero vector")
        a = a / norm
        s = math.hypot(a[0], a[1])  # sin of the angle between +z and axis
        if s == 0.0:
            # Parallel: identity; antiparallel: half turn about x (any horizontal axis is minimal).
            rot = np.eye(3) if a[2] > 0.0 else np.diag([1.0, -1.0, -1.0])
        else:
            # Rodrigues about the unit axis (z x a)/s with the angle from atan2: the
            # 1/(1 + cos) form loses orthonormality for axes within ~1e-5 rad of -z.
            k = np.array([-a[1], a[0], 0.0]) / s
            kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
            angle = math.atan2(s, a[2])
            rot = np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)
        return Pose(check_vector3(position, "position"), rot)

    @staticmethod
    def random(rng: np.random.Generator | int, position: Any, max_tilt_rad: float = 0.0) -> Pose:
        """Random pose at ``position``: uniform yaw, local ``+z`` tilted from world ``z``.

        The axis is uniform over the spherical cap of half-angle ``max_tilt_rad`` (rad, in
        ``[0, pi]``); the same number of draws is made whatever ``max_tilt_rad`` is.
        """
        gen = _as_rng(rng)
        max_tilt = _finite_float(max_tilt_rad, "max_tilt_rad")
        if not 0.0 <= max_tilt <= math.pi:
            raise ValueError(f"max_tilt_rad must be in [0, pi]; got {max_tilt_rad!r}")
        yaw = gen.uniform(0.0, 2.0 * math.pi)
        u = gen.uniform()
        azimuth = gen.uniform(0.0, 2.0 * math.pi)
        cos_t = 1.0 - u * (1.0 - math.cos(max_tilt))
        sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
        axis = np.array([sin_t * math.cos(azimuth), sin_t * math.sin(azimuth), cos_t])
        tilt = Pose.from_axis(position, axis)
        return Pose(tilt.position, tilt.rotation @ rot_z(yaw))

    def world_from_local(self, points: Any) -> np.ndarray:
        """Map local points ``(n, 3)`` or ``(3,)`` (m) to the world frame."""
        p, single = _as_points(points)
        out = p @ self.rotation.T + self.position
        return out[0] if single else out

    def local_from_world(self, points: Any) -> np.ndarray:
        """Map world points ``(n, 3)`` or ``(3,)`` (m) to the local frame."""
        p, single = _as_points(points)
        out = (p - self.position) @ self.rotation
        return out[0] if single else out

    def compose(self, other: Pose) -> Pose:
        """Return ``self ∘ other``: ``x -> self.world_from_local(other.world_from_local(x))``."""
        if not isinstance(other, Pose):
            raise ValueError(f"other must be a Pose; got {type(other).__name__}")
        return Pose(self.rotation @ other.position + self.position, self.rotation @ other.rotation)

    def inverse(self) -> Pose:
        """The inverse transform (``local_from_world`` as a pose)."""
        return Pose(-(self.rotation.T @ self.position), self.rotation.T)

    def to_dict(self) -> dict:
        """JSON-ready dict; :meth:`from_dict` restores it exactly."""
        return {"position": self.position.tolist(), "rotation": self.rotation.tolist()}

    @staticmethod
    def from_dict(d: dict) -> Pose:
        """Inverse of :meth:`to_dict`."""
        _require_keys(d, ("position", "rotation"), "pose dict")
        return Pose(d["position"], d["rotation"])


# ------------------------------------------------------------------ meridian kernels
# Kernels take local coordinate rows x, y, z, each (n,): elementwise work on contiguous
# rows is several times faster than on the columns of an (n, 3) array.
def _radial(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance ``rho`` (n,) from the local z axis and the unit radial direction (n,), (n,)."""
    rho = np.sqrt(x * x + y * y)
    on_axis = rho < 1e-300
    safe = np.where(on_axis, 1.0, rho)
    # Any azimuth will do on the axis.
    return rho, np.where(on_axis, 1.0, x / safe), np.where(on_axis, 0.0, y / safe)


def _closest_on_segment(
    rho: np.ndarray, z: np.ndarray, a: tuple[float, float], b: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point ``(rho, z)`` and squared distance of meridian points to segment a-b."""
    er, ez = b[0] - a[0], b[1] - a[1]
    t = np.clip(((rho - a[0]) * er + (z - a[1]) * ez) / (er * er + ez * ez), 0.0, 1.0)
    cr, cz = a[0] + t * er, a[1] + t * ez
    return cr, cz, (rho - cr) ** 2 + (z - cz) ** 2


# -------------------------------------------------------------------------- primitives
class _PrimitiveMixin:
    """Behaviour shared by every primitive; subclasses define the local geometry."""

    kind: ClassVar[Shape]
    pose: Pose

    # subclasses: height, _centroid_height, bounding_radius, half_extent_at, and the local
    # kernels _sd_local(x, y, z) -> (n,) and _closest_local(x, y, z) -> (3, n)
    @property
    def axis(self) -> np.ndarray:
        """(3,) world unit vector of the local ``+z`` axis."""
        return self.pose.rotation[:, 2].copy()

    @property
    def base_center(self) -> np.ndarray:
        """(3,) world position of the base centre (m)."""
        return self.pose.position.copy()

    @property
    def top_center(self) -> np.ndarray:
        """(3,) world position of the top centre, or apex for the cone (m)."""
        return self.pose.position + self.height * self.pose.rotation[:, 2]

    def centroid(self) -> np.ndarray:
        """(3,) world position of the centroid of the solid (m)."""
        return self.pose.position + self._centroid_height * self.pose.rotation[:, 2]

    def _check_height(self, h: Any) -> float:
        hv = _finite_float(h, "h")
        if not 0.0 <= hv <= self.height:
            raise ValueError(f"h must be in [0, height={self.height}]; got {h!r}")
        return hv

    def signed_distance(self, points: Any) -> np.ndarray | float:
        """Exact signed distance (m) of world points ``(n, 3)`` -> ``(n,)``; negative inside.

        A single point ``(3,)`` gives a float.
        """
        p, single = _as_points(points)
        sd = self._signed_distance_valid(p)
        return float(sd[0]) if single else sd

    def _local_rows(self, p: np.ndarray) -> np.ndarray:
        """(3, n) local coordinates of validated ``(n, 3)`` world points."""
        rot = self.pose.rotation
        return rot.T @ p.T - (rot.T @ self.pose.position)[:, None]

    def _signed_distance_valid(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of already validated ``(n, 3)`` world points."""
        x, y, z = self._local_rows(p)
        return self._sd_local(x, y, z) + 0.0  # + 0.0 turns -0.0 into 0.0

    def closest_point(self, points: Any) -> np.ndarray:
        """Closest point on the surface ``(n, 3)`` (m, world) of points ``(n, 3)``, inside or out."""
        p, single = _as_points(points)
        x, y, z = self._local_rows(p)
        out = (self.pose.rotation @ self._closest_local(x, y, z)).T + self.pose.position
        return out[0] if single else out

    def collides(self, points: Any, margin: float = 0.0) -> np.ndarray | bool:
        """``(n,)`` bool: signed distance ``< margin`` (m, non-negative)."""
        m = _margin(margin)
        sd = self.signed_distance(points)
        return bool(sd < m) if isinstance(sd, float) else sd < m

    def transformed(self, pose: Pose) -> _PrimitiveMixin:
        """The same primitive moved rigidly by ``pose`` (new pose = ``pose ∘ self.pose``)."""
        return replace(self, pose=pose.compose(self.pose))  # type: ignore[type-var]

    def _pose_check(self) -> None:
        if not isinstance(self.pose, Pose):
            raise ValueError(f"pose must be a Pose; got {type(self.pose).__name__}")


@dataclass(frozen=True)
class Cylinder(_PrimitiveMixin):
    """Solid capped right circular cylinder: radius (m), height (m), base on local z = 0."""

    radius: float
    height: float
    pose: Pose = field(default_factory=Pose.identity)
    kind: ClassVar[Shape] = Shape.CYLINDER

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))
        object.__setattr__(self, "height", _positive(self.height, "height"))
        self._pose_check()

    @property
    def _centroid_height(self) -> float:
        return 0.5 * self.height

    @property
    def bounding_radius(self) -> float:
        """Radius (m) of the sphere about :meth:`centroid` containing the cylinder."""
        return math.hypot(self.radius, 0.5 * self.height)

    def half_extent_at(self, h: float) -> float:
        """Cross-section radius (m) at local height ``h`` in ``[0, height]``."""
        self._check_height(h)
        return self.radius

    def _sd_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        # Meridian rectangle [0, r] x [0, h]: exact outside (corner = rim) and inside.
        dr = np.sqrt(x * x + y * y) - self.radius
        dz = np.abs(z - 0.5 * self.height) - 0.5 * self.height
        pr, pz = np.maximum(dr, 0.0), np.maximum(dz, 0.0)
        return np.sqrt(pr * pr + pz * pz) + np.minimum(np.maximum(dr, dz), 0.0)

    def _closest_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        r, h = self.radius, self.height
        rho, ux, uy = _radial(x, y)
        cr, cz = np.minimum(rho, r), np.clip(z, 0.0, h)  # outside: clamp to the solid
        inside = (rho <= r) & (z >= 0.0) & (z <= h)
        # Inside: go to the nearest of the side, the base and the top.
        side = inside & (r - rho <= np.minimum(z, h - z))
        base = inside & ~side & (z <= h - z)
        top = inside & ~side & ~base
        cr = np.where(side, r, cr)
        cz = np.where(base, 0.0, np.where(top, h, cz))
        return np.stack([cr * ux, cr * uy, cz])

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "radius": self.radius, "height": self.height,
                "pose": self.pose.to_dict()}


@dataclass(frozen=True)
class Cone(_PrimitiveMixin):
    """Solid right circular cone: base disk of ``base_radius`` (m) on local z = 0, apex at
    local ``(0, 0, height)``."""

    base_radius: float
    height: float
    pose: Pose = field(default_factory=Pose.identity)
    kind: ClassVar[Shape] = Shape.CONE

    def __post_init__(self) -> None:
        object.__setattr__(self, "base_radius", _positive(self.base_radius, "base_radius"))
        object.__setattr__(self, "height", _positive(self.height, "height"))
        self._pose_check()

    @property
    def _centroid_height(self) -> float:
        return 0.25 * self.height

    @property
    def bounding_radius(self) -> float:
        """Radius (m) of the sphere about :meth:`centroid` containing the cone."""
        return max(0.75 * self.height, math.hypot(self.base_radius, 0.25 * self.height))

    def half_extent_at(self, h: float) -> float:
        """Cross-section radius (m) at local height ``h`` in ``[0, height]``."""
        hv = self._check_height(h)
        return self.base_radius * (1.0 - hv / self.height)

    def _meridian(self, x: np.ndarray, y: np.ndarray, z: np.ndarray):
        """Nearest of the base segment (0,0)-(r,0) and the slant (r,0)-(0,h) in (rho, z).

        For rho >= 0 these two segments are the whole boundary of the symmetric section
        nearest the point; the axis itself is not surface.
        """
        r, h = self.base_radius, self.height
        rho, ux, uy = _radial(x, y)
        br, bz, bd2 = _closest_on_segment(rho, z, (0.0, 0.0), (r, 0.0))
        sr, sz, sd2 = _closest_on_segment(rho, z, (r, 0.0), (0.0, h))
        base = bd2 <= sd2
        return rho, ux, uy, np.where(base, br, sr), np.where(base, bz, sz), np.minimum(bd2, sd2)

    def _sd_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        r, h = self.base_radius, self.height
        rho, _, _, _, _, d2 = self._meridian(x, y, z)
        inside = (z >= 0.0) & (rho * h <= r * (h - z))
        d = np.sqrt(d2)
        return np.where(inside, -d, d)

    def _closest_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        _, ux, uy, cr, cz, _ = self._meridian(x, y, z)
        return np.stack([cr * ux, cr * uy, cz])

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "base_radius": self.base_radius, "height": self.height,
                "pose": self.pose.to_dict()}


@dataclass(frozen=True)
class Box(_PrimitiveMixin):
    """Solid box: local x in [-size_x/2, size_x/2], y in [-size_y/2, size_y/2], z in [0, size_z]
    (m)."""

    size_x: float
    size_y: float
    size_z: float
    pose: Pose = field(default_factory=Pose.identity)
    kind: ClassVar[Shape] = Shape.BOX

    def __post_init__(self) -> None:
        for name in ("size_x", "size_y", "size_z"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        self._pose_check()

    @property
    def height(self) -> float:
        """Height along the local z axis (m): ``size_z``."""
        return self.size_z

    @property
    def _centroid_height(self) -> float:
        return 0.5 * self.size_z

    @property
    def bounding_radius(self) -> float:
        """Radius (m) of the sphere about :meth:`centroid` containing the box."""
        return 0.5 * math.sqrt(self.size_x**2 + self.size_y**2 + self.size_z**2)

    def half_extent_at(self, h: float) -> np.ndarray:
        """(2,) half sizes (m) along local x and y of the cross-section at height ``h``."""
        self._check_height(h)
        return np.array([0.5 * self.size_x, 0.5 * self.size_y])

    def _sd_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        hx, hy, hz = 0.5 * self.size_x, 0.5 * self.size_y, 0.5 * self.size_z
        dx, dy, dz = np.abs(x) - hx, np.abs(y) - hy, np.abs(z - hz) - hz
        px, py, pz = np.maximum(dx, 0.0), np.maximum(dy, 0.0), np.maximum(dz, 0.0)
        inner = np.minimum(np.maximum(np.maximum(dx, dy), dz), 0.0)
        return np.sqrt(px * px + py * py + pz * pz) + inner

    def _closest_local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        half = 0.5 * np.array([[self.size_x], [self.size_y], [self.size_z]])  # (3, 1)
        q = np.stack([x, y, z - half[2, 0]])
        d = np.abs(q) - half
        closest = np.clip(q, -half, half)
        # Inside: push the coordinate of the nearest face onto that face.
        cols = np.flatnonzero((d <= 0.0).all(axis=0))
        k = np.argmax(d[:, cols], axis=0)
        closest[k, cols] = np.where(q[k, cols] >= 0.0, half[k, 0], -half[k, 0])
        closest[2] += half[2, 0]
        return closest

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "size_x": self.size_x, "size_y": self.size_y,
                "size_z": self.size_z, "pose": self.pose.to_dict()}


Primitive = Cylinder | Cone | Box
#: The primitive classes (for ``isinstance``).
PRIMITIVE_TYPES = (Cylinder, Cone, Box)
_FIELDS = {
    Shape.CYLINDER: (Cylinder, ("radius", "height")),
    Shape.CONE: (Cone, ("base_radius", "height")),
    Shape.BOX: (Box, ("size_x", "size_y", "size_z")),
}


def primitive_from_dict(d: dict) -> Primitive:
    """Rebuild a primitive from its :meth:`to_dict` form (``"kind"`` selects the class)."""
    _require_keys(d, ("kind", "pose"), "primitive dict")
    kind = parse_shape(d["kind"])
    cls, names = _FIELDS[kind]
    _require_keys(d, names, f"{kind.value} dict")
    return cls(*(d[n] for n in names), pose=Pose.from_dict(d["pose"]))

