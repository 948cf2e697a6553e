"""The simulated world: scenes of solid primitives above a ground plane.

The primitives themselves (:class:`Pose`, :class:`Cylinder`, :class:`Cone`, :class:`Box`,
their exact signed distances) live in :mod:`autocomplete3d.geometry.primitives`, the layer
the online pipeline stands on; they are re-exported here. This module adds what only the
simulator needs: seeded random primitives and :class:`Scene` (several primitives, random
placement, JSON round trip).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from autocomplete3d.geometry.frames import ROTATION_TOL
from autocomplete3d.geometry.primitives import (
    PRIMITIVE_TYPES,
    Box,
    Cone,
    Cylinder,
    Pose,
    Primitive,
    _as_points,
    _as_rng,
    _finite_float,
    _margin,
    _positive,
    _require_keys,
    primitive_from_dict,
)
from autocomplete3d.types import SHAPES, Shape, parse_shape

__all__ = [
    "Pose",
    "Cylinder",
    "Cone",
    "Box",
    "Primitive",
    "Scene",
    "primitive_from_dict",
    "random_primitive",
    "SCENE_FORMAT",
    "SCENE_VERSION",
    "ROTATION_TOL",
]

#: Size ranges of random primitives, like the thesis's Gazebo shapes (m).
RADIUS_RANGE_M = (1.0, 4.0)
HALF_SIZE_RANGE_M = (1.0, 4.0)
HEIGHT_RANGE_M = (3.0, 10.0)

#: Placement attempts per primitive before :meth:`Scene.random` gives up.
MAX_PLACEMENT_ATTEMPTS = 2000

SCENE_FORMAT = "autocomplete3d.scene"
SCENE_VERSION = 1


def random_primitive(
    rng: np.random.Generator | int, kind: Shape | str, position: Any, max_tilt_rad: float = 0.0
) -> Primitive:
    """A primitive of ``kind`` with its base centre at ``position`` (3,) m and random size/pose.

    Radii and half sizes are uniform in 1-4 m, heights in 3-10 m (like the thesis's Gazebo
    shapes); the pose is :meth:`Pose.random` with tilt up to ``max_tilt_rad``.
    """
    gen = _as_rng(rng)
    shape = parse_shape(kind)
    if shape is Shape.BOX:
        sx, sy = 2.0 * gen.uniform(*HALF_SIZE_RANGE_M, size=2)
        sz = gen.uniform(*HEIGHT_RANGE_M)
        return Box(float(sx), float(sy), float(sz), Pose.random(gen, position, max_tilt_rad))
    radius = gen.uniform(*RADIUS_RANGE_M)
    height = gen.uniform(*HEIGHT_RANGE_M)
    cls = Cylinder if shape is Shape.CYLINDER else Cone
    return cls(float(radius), float(height), Pose.random(gen, position, max_tilt_rad))


# ------------------------------------------------------------------------------- scene
@dataclass(frozen=True)
class Scene:
    """Several primitives above a ground plane ``z = ground_z`` (m)."""

    primitives: tuple[Primitive, ...]
    ground_z: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.primitives, (str, bytes)) or not isinstance(
            self.primitives, Sequence
        ):
            raise ValueError("primitives must be a sequence of Cylinder, Cone or Box")
        prims = tuple(self.primitives)
        for i, p in enumerate(prims):
            if not isinstance(p, PRIMITIVE_TYPES):
                raise ValueError(f"primitives[{i}] is not a primitive: {type(p).__name__}")
        object.__setattr__(self, "primitives", prims)
        object.__setattr__(self, "ground_z", _finite_float(self.ground_z, "ground_z"))

    def _distance_matrix(self, p: np.ndarray) -> np.ndarray:
        """(k, n) signed distances of every primitive to every point."""
        if not self.primitives:
            return np.full((1, p.shape[0]), np.inf)
        return np.stack([prim._signed_distance_valid(p) for prim in self.primitives])

    def signed_distance(self, points: Any) -> np.ndarray | float:
        """(n,) m: minimum signed distance over the primitives (ground excluded; +inf if none)."""
        p, single = _as_points(points)
        sd = self._distance_matrix(p).min(axis=0)
        return float(sd[0]) if single else sd

    def nearest(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """((n,) signed distance m, (n,) int index of the nearest primitive; -1 if none)."""
        p, _ = _as_points(points)
        mat = self._distance_matrix(p)
        idx = np.argmin(mat, axis=0)
        dist = mat[idx, np.arange(p.shape[0])]
        if not self.primitives:
            idx = np.full(p.shape[0], -1)
        return dist, idx.astype(int)

    def collides(self, points: Any, margin: float = 0.0) -> np.ndarray | bool:
        """(n,) bool: within ``margin`` (m) of any primitive or below ``ground_z + margin``."""
        m = _margin(margin)
        p, single = _as_points(points)
        hit = (self._distance_matrix(p).min(axis=0) < m) | (p[:, 2] < self.ground_z + m)
        return bool(hit[0]) if single else hit

    @staticmethod
    def random(
        seed: int,
        n: int = 3,
        kinds: Sequence[Shape | str] | None = None,
        extent_m: float = 30.0,
        min_gap_m: float = 6.0,
        max_tilt_rad: float = 0.0,
    ) -> Scene:
        """A seeded scene of ``n`` primitives with bases on the ground, none overlapping.

        Parameters
        ----------
        seed : int, seed of ``numpy.random.default_rng``.
        n : number of primitives.
        kinds : the kind of each primitive (length ``n``), or None to draw each uniformly.
        extent_m : side (m) of the square, centred on the origin, holding the base centres.
        min_gap_m : minimum gap (m) between the bounding spheres of any two primitives.
        max_tilt_rad : maximum tilt of each axis from vertical (rad, in [0, pi/2]).
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"seed must be an int; got {seed!r}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative int; got {n!r}")
        extent = _positive(extent_m, "extent_m")
        gap = _finite_float(min_gap_m, "min_gap_m")
        if gap < 0.0:
            raise ValueError(f"min_gap_m must be non-negative; got {min_gap_m!r}")
        tilt = _finite_float(max_tilt_rad, "max_tilt_rad")
        if not 0.0 <= tilt <= 0.5 * math.pi:
            raise ValueError(f"max_tilt_rad must be in [0, pi/2]; got {max_tilt_rad!r}")
        rng = np.random.default_rng(int(seed))
        if kinds is None:
            shapes = [SHAPES[int(i)] for i in rng.integers(len(SHAPES), size=n)]
        else:
            if isinstance(kinds, (str, Shape)):
                raise ValueError("kinds must be a sequence of shapes, one per primitive")
            shapes = [parse_shape(k) for k in kinds]
            if len(shapes) != n:
                raise ValueError(f"kinds has {len(shapes)} entries but n={n}")
        placed: list[Primitive] = []
        for i, shape in enumerate(shapes):
            for _ in range(MAX_PLACEMENT_ATTEMPTS):
                xy = rng.uniform(-0.5 * extent, 0.5 * extent, size=2)
                prim = random_primitive(rng, shape, [xy[0], xy[1], 0.0], tilt)
                c, r = prim.centroid(), prim.bounding_radius
                if all(
                    np.linalg.norm(c - q.centroid()) >= r + q.bounding_radius + gap
                    for q in placed
                ):
                    placed.append(prim)
                    break
            else:
                raise ValueError(
                    f"could not place primitive {i} of n={n} without overlap in "
                    f"extent_m={extent} with min_gap_m={gap}; enlarge extent_m or reduce n"
                )
        return Scene(tuple(placed), ground_z=0.0)

    def to_json(self) -> str:
        """JSON text; :meth:`from_json` restores the scene exactly."""
        return json.dumps({
            "format": SCENE_FORMAT,
            "version": SCENE_VERSION,
            "ground_z": self.ground_z,
            "primitives": [p.to_dict() for p in self.primitives],
        })

    @staticmethod
    def from_json(s: str) -> Scene:
        """Inverse of :meth:`to_json`; raises ValueError on malformed text or a wrong format."""
        try:
            d = json.loads(s)
        except (TypeError, json.JSONDecodeError) as exc:
            raise ValueError(f"scene JSON is not valid JSON: {exc}") from None
        _require_keys(d, ("format", "version", "ground_z", "primitives"), "scene JSON")
        if d["format"] != SCENE_FORMAT or d["version"] != SCENE_VERSION:
            raise ValueError(
                f"scene JSON has format {d['format']!r} version {d['version']!r}; "
                f"expected {SCENE_FORMAT!r} version {SCENE_VERSION}"
            )
        if not isinstance(d["primitives"], list):
            raise ValueError("scene JSON 'primitives' must be a list")
        return Scene(tuple(primitive_from_dict(p) for p in d["primitives"]), d["ground_z"])
