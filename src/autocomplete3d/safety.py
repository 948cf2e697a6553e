"""Safety of a completion, checked before it is offered and while it is flown.

The thesis's collisions came from unreliable partial motions whose fitted helix cut into the
shape (§4.4, §5.2). A completion here must keep

* the airframe ``min_clearance_m`` clear of the obstacle being circled: the true primitive
  when the scene knows it (the simulator), otherwise an **estimate from the fit**: the
  solid inside the helix's inner surface, shrunk by ``assumed_standoff_m`` (a pilot orbits a
  few metres off the surface; :func:`estimated_obstacle`);
* the same clearance from every other known obstacle of the scene;
* the airframe centre at least ``altitude_floor_m`` above the ground;
* inside the optional :class:`Geofence`.

A completion that breaks the clearance or the floor by at most ``max_adjust_m`` is
**adjusted** (unless the path enters the solid: then the fit is wrong, and it is refused):
each point is pushed out along the outward normal of the nearest obstacle (or
up, for the floor) by what it lacks, and the push is spread along the path as a tent of slope
``adjust_slope`` (metres of push per metre of path) so the path bends smoothly instead of
kinking. What still fails after adjusting, needs more than ``max_adjust_m``, or leaves the
geofence is **not offered**; :class:`SafetyReport` says why in a sentence.

While a completion is flown, :meth:`SafetyChecker.monitor` checks the vehicle's position and
where its velocity takes it within ``brake_time_s``; a breach of ``abort_clearance_m``, the
floor or the fence stops the autopilot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from autocomplete3d.geometry.arc import cumulative_arc_length
from autocomplete3d.geometry.primitives import Box, Cone, Cylinder, Pose, Primitive
from autocomplete3d.types import Shape

__all__ = [
    "Geofence",
    "SafetyConfig",
    "SafetyStatus",
    "SafetyReport",
    "SafetyChecker",
    "estimated_obstacle",
]


#: Rounds of pushing a completion out to ``min_clearance_m`` (each pushes by what is still
#: lacking); a completion that needs more is refused.
_ADJUST_ROUNDS = 6
#: Rounds when a larger gap (the pilot's standoff, ``min_gap_m``) is asked for: the push is
#: longer and converges more slowly.
_KEEP_ROUNDS = 30


def _pos(name: str, value: Any, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be finite and {'>=' if allow_zero else '>'} 0, "
                         f"got {value!r}")
    return v


def _points(points: Any) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite")
    return p


@dataclass(frozen=True, eq=False)
class Geofence:
    """An axis-aligned box the vehicle must stay in: ``lower`` (3,) and ``upper`` (3,) world
    corners, m."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lo, hi = np.array(self.lower, dtype=float), np.array(self.upper, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo + hi)):
            raise ValueError(f"geofence corners must be finite (3,) vectors, got {lo}, {hi}")
        if np.any(hi <= lo):
            raise ValueError(f"geofence upper {hi.tolist()} must exceed lower {lo.tolist()}")
        lo.flags.writeable = hi.flags.writeable = False
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    def margin(self, points: Any) -> np.ndarray:
        """(n,) distance (m) of points (n, 3) inside the fence to its nearest face; < 0 out."""
        p = _points(points)
        return np.minimum(p - self.lower, self.upper - p).min(axis=1)


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of :class:`SafetyChecker` (SI units).

    Parameters
    ----------
    min_clearance_m : required gap between the airframe and any obstacle along a completion.
    altitude_floor_m : lowest height of the airframe centre above the ground.
    geofence : optional box to stay in.
    max_adjust_m : largest push an adjustment may make; beyond it the completion is refused.
    adjust_slope : how fast a push fades along the path, m of push per m of path.
    assumed_standoff_m : distance from the helix to the estimated obstacle's surface.
    abort_clearance_m : in flight, a gap below this stops the autopilot.
    brake_time_s : in flight, how far ahead (at the current velocity) is also checked, s.
    """

    min_clearance_m: float = 0.5
    altitude_floor_m: float = 0.5
    geofence: Geofence | None = None
    max_adjust_m: float = 1.5
    adjust_slope: float = 0.5
    assumed_standoff_m: float = 1.0
    abort_clearance_m: float = 0.2
    brake_time_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("min_clearance_m", "max_adjust_m", "adjust_slope", "assumed_standoff_m",
                     "brake_time_s"):
            object.__setattr__(self, name, _pos(name, getattr(self, name)))
        object.__setattr__(self, "abort_clearance_m",
                           _pos("abort_clearance_m", self.abort_clearance_m, allow_zero=True))
        floor = float(self.altitude_floor_m)
        if not math.isfinite(floor):
            raise ValueError(f"altitude_floor_m must be finite, got {self.altitude_floor_m!r}")
        object.__setattr__(self, "altitude_floor_m", floor)
        if self.geofence is not None and not isinstance(self.geofence, Geofence):
            raise ValueError(f"geofence must be a Geofence or None, got {self.geofence!r}")
        if self.abort_clearance_m > self.min_clearance_m:
            raise ValueError(f"abort_clearance_m {self.abort_clearance_m} must not exceed "
                             f"min_clearance_m {self.min_clearance_m}")


class SafetyStatus(StrEnum):
    """Verdict on a completion; the values are readable sentences."""

    SAFE = "the completion keeps clear of the obstacles, the ground and the geofence"
    ADJUSTED = "the completion was moved to keep clear"
    TOO_CLOSE = "the completion would pass too close to an obstacle"
    BELOW_FLOOR = "the completion would fly below the altitude floor"
    OUTSIDE_GEOFENCE = "the completion would leave the geofence"


@dataclass(frozen=True, eq=False)
class SafetyReport:
    """The outcome of :meth:`SafetyChecker.check`.

    Parameters
    ----------
    status : :class:`SafetyStatus`.
    positions : (m, 3) the completion as it may be flown (adjusted if ``ADJUSTED``), m.
    min_clearance_m : smallest airframe gap along ``positions`` (inf without obstacles), m.
    clearance_before_m : the same for the completion as given, m.
    max_adjustment_m : largest push applied, m (0 unless adjusted).
    obstacle : the obstacle (or "ground", "geofence") that limited it, "" if none.
    reason : a sentence for the pilot.
    """

    status: SafetyStatus
    positions: np.ndarray
    min_clearance_m: float
    clearance_before_m: float
    max_adjustment_m: float
    obstacle: str
    reason: str

    @property
    def ok(self) -> bool:
        """True if the completion may be offered and flown (SAFE or ADJUSTED)."""
        return self.status in (SafetyStatus.SAFE, SafetyStatus.ADJUSTED)

    @property
    def adjusted(self) -> bool:
        """True if :attr:`positions` differ from the completion that was checked."""
        return self.status is SafetyStatus.ADJUSTED


def estimated_obstacle(params: Any, s_range: tuple[float, float], standoff_m: float = 1.0,
                       margin_m: float = 1.0) -> Primitive | None:
    """The obstacle a fitted helix is presumed to orbit, as a solid primitive.

    Parameters
    ----------
    params : a :class:`~autocomplete3d.geometry.helices.HelixParams`.
    s_range : (s0, s1) travelled angles (rad) the motion covers (partial plus completion).
    standoff_m : distance inward from the helix's inner surface to the obstacle's surface.
    margin_m : how far the solid extends beyond the motion's height range along the axis.

    Returns
    -------
    A Cylinder, Cone or Box in the helix frame, or ``None`` if the helix is too tight to hold
    an obstacle ``standoff_m`` inside it.
    """
    d = _pos("standoff_m", standoff_m)
    s = np.linspace(float(s_range[0]), float(s_range[1]), 64)
    local = params.local_points(s)
    rho = np.hypot(local[:, 0], local[:, 1])
    z = local[:, 2]
    z_lo, z_hi = float(z.min()) - margin_m, float(z.max()) + margin_m
    rot = np.asarray(params.rotation, dtype=float)
    origin = np.asarray(params.translation, dtype=float)
    axis = rot[:, 2]

    def cylinder(radius: float) -> Cylinder | None:
        if radius <= 0.05:
            return None
        return Cylinder(radius, z_hi - z_lo, Pose(origin + z_lo * axis, rot))

    if params.shape is Shape.BOX:
        a, b = params.half_sizes_m
        # The helix's corners are arcs of radius rc about (a - rc, b - rc); a sharp box with
        # its sides d inside keeps only rc - sqrt(2) (rc - d) < d from them. Move the sides in
        # until the corners keep d too.
        rc = min(max(float(params.corner_radius_m), 0.0), a, b)
        side = max(d, rc * (1.0 - math.sqrt(0.5)) + d * math.sqrt(0.5))
        ha, hb = a - side, b - side
        if min(ha, hb) <= 0.05:
            return None
        return Box(2.0 * ha, 2.0 * hb, z_hi - z_lo, Pose(origin + z_lo * axis, rot))
    if params.shape is Shape.CYLINDER or float(z.max() - z.min()) < 0.3:
        return cylinder(float(rho.min()) - d)
    # Cone: inner surface rho(z) - d with rho linear in height (least squares).
    slope, intercept = np.polyfit(z, rho, 1)
    if abs(slope) < 0.02:
        return cylinder(float(rho.min()) - d)
    z_apex = (d - intercept) / slope
    if slope < 0.0:  # narrowing along +axis: base below
        base_r = intercept + slope * z_lo - d
        height = z_apex - z_lo
        pose = Pose(origin + z_lo * axis, rot)
    else:  # narrowing along -axis: base above, pointing down
        base_r = intercept + slope * z_hi - d
        height = z_hi - z_apex
        pose = Pose(origin + z_hi * axis, rot @ np.diag([1.0, -1.0, -1.0]))
    if base_r <= 0.05 or height <= 0.05:
        return None
    return Cone(float(base_r), float(height), pose)


def _label(prim: Primitive, name: str) -> str:
    return f"{name} {prim.kind.value}"


class SafetyChecker:
    """Clearance checks against a scene and/or an estimated obstacle.

    Parameters
    ----------
    vehicle_radius_m : airframe radius, m (gaps are measured from the airframe sphere).
    scene : known obstacles and ground (anything with ``primitives`` and ``ground_z``), or
        ``None``: ground at z = 0 and no known obstacles.
    config : limits; defaults if ``None``.
    """

    def __init__(self, vehicle_radius_m: float, scene: Any = None,
                 config: SafetyConfig | None = None) -> None:
        self.vehicle_radius_m = _pos("vehicle_radius_m", vehicle_radius_m, allow_zero=True)
        self.config = SafetyConfig() if config is None else config
        if not isinstance(self.config, SafetyConfig):
            raise ValueError(f"config must be a SafetyConfig, got {type(config).__name__}")
        self.scene = scene
        self.ground_z = float(getattr(scene, "ground_z", 0.0)) if scene is not None else 0.0
        self._known = tuple(getattr(scene, "primitives", ())) if scene is not None else ()

    # ------------------------------------------------------------------ obstacles
    def target_index(self, positions: Any, within_m: float = 6.0) -> int | None:
        """Index of the known primitive the motion ``positions`` (n, 3) orbits (the nearest
        on average), or ``None`` if none is within ``within_m`` m."""
        if not self._known:
            return None
        p = _points(positions)
        d = np.stack([np.asarray(q.signed_distance(p)).reshape(-1) for q in self._known])
        mean = d.mean(axis=1)
        i = int(np.argmin(mean))
        return i if mean[i] <= within_m else None

    def _obstacles(self, estimate: Primitive | None, target: int | None
                   ) -> list[tuple[str, Primitive]]:
        out = []
        for i, q in enumerate(self._known):
            out.append((_label(q, "the" if i == target else "a nearby"), q))
        if estimate is not None:
            out.append((_label(estimate, "the estimated"), estimate))
        return out

    def _gaps(self, p: np.ndarray, obstacles: list[tuple[str, Primitive]]
              ) -> tuple[np.ndarray, np.ndarray]:
        """(n,) smallest airframe gap and (n,) index of the obstacle giving it (-1: none)."""
        if not obstacles:
            return np.full(len(p), np.inf), np.full(len(p), -1)
        d = np.stack([np.asarray(q.signed_distance(p)).reshape(-1) for _, q in obstacles])
        k = np.argmin(d, axis=0)
        return d[k, np.arange(len(p))] - self.vehicle_radius_m, k

    def clearance(self, points: Any, estimate: Primitive | None = None) -> np.ndarray:
        """(n,) airframe gap (m) of points (n, 3) to the known and estimated obstacles."""
        return self._gaps(_points(points), self._obstacles(estimate, None))[0]

    # ------------------------------------------------------------------ checks
    def _push(self, p: np.ndarray, need: np.ndarray) -> np.ndarray:
        """(n,) push of each point: ``need`` (n,) spread along the path as a rounded tent."""
        cum = cumulative_arc_length(p)
        idx = np.flatnonzero(need > 0.0)
        if idx.size == 0:
            return np.zeros(len(p))
        tent = need[idx][None, :] - self.config.adjust_slope * np.abs(
            cum[:, None] - cum[idx][None, :])
        push = np.maximum(tent.max(axis=1), 0.0)
        # Round the tent's peak: Gaussian smoothing along the arc length (sigma 0.5 m).
        w = np.exp(-0.5 * ((cum[:, None] - cum[None, :]) / 0.5) ** 2)
        return (w @ push) / w.sum(axis=1)

    def check(self, positions: Any, estimate: Primitive | None = None,
              target: int | None = None, min_gap_m: float | None = None) -> SafetyReport:
        """Check (and if needed adjust) a completion ``positions`` (m, 3) m.

        ``estimate`` is the estimated obstacle being circled (when the scene does not know
        it); ``target`` the index in the scene of the one being circled, for the wording;
        ``min_gap_m`` a larger gap to keep than ``min_clearance_m`` (the pilot's standoff).
        """
        cfg = self.config
        p0 = _points(positions)
        if len(p0) < 2:
            raise ValueError(f"a completion needs at least 2 points, got {len(p0)}")
        obstacles = self._obstacles(estimate, target)
        need_gap = cfg.min_clearance_m
        if min_gap_m is not None:
            need_gap = max(need_gap, _pos("min_gap_m", min_gap_m))
        floor = self.ground_z + cfg.altitude_floor_m
        gaps0, k0 = self._gaps(p0, obstacles)
        before = float(gaps0.min())
        depth = -(before + self.vehicle_radius_m)
        if depth > 0.0:
            # The path itself enters the solid: no pilot flies there, so the fit is wrong
            # there, and pushing the path out would only hide it.
            name0 = obstacles[int(k0[int(np.argmin(gaps0))])][0]
            return SafetyReport(
                SafetyStatus.TOO_CLOSE, p0, before, before, 0.0, name0,
                f"{SafetyStatus.TOO_CLOSE.value}: it would go {depth:.2f} m into {name0}, so "
                f"the fit is wrong there (not pushed out); not offered")
        if cfg.geofence is not None:
            m = cfg.geofence.margin(p0)
            if m.min() < 0.0:
                i = int(np.argmin(m))
                return SafetyReport(
                    SafetyStatus.OUTSIDE_GEOFENCE, p0, before, before, 0.0, "geofence",
                    f"{SafetyStatus.OUTSIDE_GEOFENCE.value}: point {i} is "
                    f"{-m[i]:.2f} m outside it; not offered")
        dip = float((floor - p0[:, 2]).max())
        if dip > cfg.max_adjust_m:
            return SafetyReport(
                SafetyStatus.BELOW_FLOOR, p0, before, before, 0.0, "ground",
                f"{SafetyStatus.BELOW_FLOOR.value}: it would go down to {p0[:, 2].min():.2f} m, "
                f"{dip:.2f} m under the floor {floor:.2f} m; not offered")
        p = p0.copy()
        for _ in range(_ADJUST_ROUNDS if min_gap_m is None else _KEEP_ROUNDS):
            gaps, k = self._gaps(p, obstacles)
            low = floor - p[:, 2]
            if gaps.min() >= need_gap - 1e-6 and low.max() <= 1e-6:
                break
            normals = np.zeros_like(p)
            need = np.maximum(need_gap - gaps, 0.0)
            for j, (_, q) in enumerate(obstacles):
                rows = np.flatnonzero(k == j)
                if rows.size == 0:
                    continue
                c = np.asarray(q.closest_point(p[rows])).reshape(-1, 3)
                sd = np.asarray(q.signed_distance(p[rows])).reshape(-1)
                out = (p[rows] - c) * np.sign(sd + 1e-12)[:, None]
                normals[rows] = out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True),
                                                 1e-12)
            push = self._push(p, need * 1.1)
            up = self._push(p, np.maximum(low, 0.0) * 1.1)
            shift = push[:, None] * normals
            shift[:, 2] += up
            p = p + shift
        gaps, k = self._gaps(p, obstacles)
        moved = float(np.linalg.norm(p - p0, axis=1).max())
        i = int(np.argmin(gaps))
        name = obstacles[int(k[i])][0] if obstacles else ""
        if float(p[:, 2].min()) < floor - 1e-3:
            return SafetyReport(
                SafetyStatus.BELOW_FLOOR, p0, before, before, moved, "ground",
                f"{SafetyStatus.BELOW_FLOOR.value}: it cannot be raised above the floor "
                f"{floor:.2f} m and kept clear of the obstacles; not offered")
        if gaps[i] < need_gap - 1e-3 or moved > cfg.max_adjust_m:
            j = int(np.argmin(gaps0))
            name0 = obstacles[int(k0[j])][0] if obstacles else ""
            why = (f"it would pass {before:.2f} m from {name0} (needs {need_gap:.2f} m)"
                   + (f" and keeping clear would move it {moved:.2f} m, more than "
                      f"{cfg.max_adjust_m:.2f} m" if moved > cfg.max_adjust_m else ""))
            return SafetyReport(SafetyStatus.TOO_CLOSE, p0, before, before, moved, name0,
                                f"{SafetyStatus.TOO_CLOSE.value}: {why}; not offered")
        if moved <= 1e-9:
            return SafetyReport(SafetyStatus.SAFE, p0, before, before, 0.0, name,
                                SafetyStatus.SAFE.value)
        j = int(np.argmin(gaps0))
        what = obstacles[int(k0[j])][0] if before < need_gap and obstacles else "the ground"
        return SafetyReport(
            SafetyStatus.ADJUSTED, p, float(gaps[i]), before, moved, what,
            f"{SafetyStatus.ADJUSTED.value}: it passed {before:.2f} m from {what}; "
            f"moved by up to {moved:.2f} m to keep {need_gap:.2f} m clear"
            if what != "the ground" else
            f"{SafetyStatus.ADJUSTED.value}: raised by up to {moved:.2f} m above the "
            f"altitude floor {floor:.2f} m")

    def monitor(self, position: Any, velocity: Any, estimate: Primitive | None = None
                ) -> tuple[float, str | None]:
        """In-flight check: the airframe gap (m) now, and a reason to stop or ``None``.

        Checks the position and where ``velocity`` takes it within ``brake_time_s``.
        """
        cfg = self.config
        p = _points(position)[0]
        ahead = p + cfg.brake_time_s * _points(velocity)[0]
        pts = np.stack([p, 0.5 * (p + ahead), ahead])
        gaps = self.clearance(pts, estimate)
        gap_now = float(gaps[0])
        if gaps.min() < cfg.abort_clearance_m:
            when = "now" if gap_now < cfg.abort_clearance_m else (
                f"within {cfg.brake_time_s:.1f} s at this velocity")
            return gap_now, (f"stopped: the airframe would be {float(gaps.min()):.2f} m from an "
                             f"obstacle {when} (limit {cfg.abort_clearance_m:.2f} m)")
        floor = self.ground_z + cfg.altitude_floor_m
        if p[2] < floor - 0.25:
            return gap_now, (f"stopped: {p[2]:.2f} m high, below the altitude floor "
                             f"{floor:.2f} m")
        if cfg.geofence is not None and cfg.geofence.margin(p.reshape(1, 3))[0] < 0.0:
            return gap_now, "stopped: the vehicle left the geofence"
        return gap_now, None
