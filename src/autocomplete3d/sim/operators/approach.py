"""How a flight gets to its orbit: take-off, hover, transit, or out from the object's foot.

Real flights do not start on the orbit: the vehicle takes off, often hovers, and flies to the
object first. An :class:`Approach` is the plan of that part, a sequence of :class:`Leg` s
(climb, hover, transit) ending at the orbit's start ``task.intended_point(0)``;
:func:`random_approach` draws one of each :class:`ApproachKind`. A :class:`Mission` is the
streaming reference an operator follows: the current leg's target point, the feed-forward
velocity along it and, once the last leg is done, the orbit itself. The sample at which the
mission switches to the orbit is the flight's ``orbit_start_index`` truth.

Positions are world ENU (m); the ground is ``z = ground_z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from autocomplete3d.geometry.arc import cumulative_arc_length
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.types import read_only

__all__ = [
    "ApproachKind",
    "APPROACH_KINDS",
    "LegKind",
    "Leg",
    "Approach",
    "no_approach",
    "random_approach",
    "Phase",
    "Reference",
    "Mission",
    "wrap_mod",
]

_TWO_PI = 2.0 * math.pi


def wrap_mod(angle: float) -> float:
    """``angle`` rad wrapped to [-pi, pi) by the modulo, an angle already in that range too
    (which it may round by an ulp, where :func:`~autocomplete3d.geometry.frames.wrap_angle`
    returns it as it is): the rounding every operator of this package flies with."""
    return (angle + math.pi) % _TWO_PI - math.pi
#: Clearance every approach path keeps from the object, beyond the airframe radius, m.
APPROACH_CLEARANCE_M = 0.4


class ApproachKind(StrEnum):
    """What happens before the orbit (values are readable)."""

    NONE = "none"
    HOVER = "hover"
    TAKEOFF = "takeoff"
    STRAIGHT = "straight"
    CURVED = "curved"
    CENTRE = "centre"

    @property
    def description(self) -> str:
        return _DESCRIPTIONS[self]


_DESCRIPTIONS = {
    ApproachKind.NONE: "starts hovering on the orbit",
    ApproachKind.HOVER: "hovers at the orbit's start for a few seconds first",
    ApproachKind.TAKEOFF: "takes off below the orbit's start and climbs to it",
    ApproachKind.STRAIGHT: "flies straight to the orbit from 3-15 m away (perhaps after a "
                           "take-off)",
    ApproachKind.CURVED: "sweeps in along a curve from 3-15 m away, merging with the orbit",
    ApproachKind.CENTRE: "takes off at the object's foot, climbs, and flies out to the orbit",
}

#: The kinds a flight with an approach draws from.
APPROACH_KINDS: tuple[ApproachKind, ...] = (
    ApproachKind.TAKEOFF, ApproachKind.HOVER, ApproachKind.STRAIGHT, ApproachKind.CURVED,
    ApproachKind.CENTRE,
)


class LegKind(StrEnum):
    CLIMB = "climb"
    HOVER = "hover"
    TRANSIT = "transit"


@dataclass(frozen=True, eq=False)
class Leg:
    """One part of an approach.

    Parameters
    ----------
    kind : climb (vertical path), hover (hold ``path[-1]`` for ``hold_s``) or transit.
    path : (m, 2<=m) world points, m, of the path flown (one point for a hover).
    hold_s : how long a hover lasts, s (0 for the others).
    """

    kind: LegKind
    path: np.ndarray
    hold_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", LegKind(self.kind))
        p = read_only(self.path)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 1 or not np.all(np.isfinite(p)):
            raise ValueError(f"path must be finite with shape (m, 3), got {p.shape}")
        if self.kind is not LegKind.HOVER and len(p) < 2:
            raise ValueError(f"a {self.kind.value} leg needs at least 2 points")
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0.0):
            raise ValueError(f"hold_s must be >= 0, got {self.hold_s!r}")
        object.__setattr__(self, "path", p)
        object.__setattr__(self, "_s", read_only(cumulative_arc_length(p)))

    @property
    def length_m(self) -> float:
        return float(self._s[-1])

    @property
    def end(self) -> np.ndarray:
        return self.path[-1]

    def point_at(self, s: float) -> np.ndarray:
        """The point (3,) m at arc length ``s`` m (clipped to the leg)."""
        s = min(max(s, 0.0), self.length_m)
        return np.array([np.interp(s, self._s, self.path[:, k]) for k in range(3)])

    def tangent_at(self, s: float) -> np.ndarray:
        """Unit tangent (3,) at arc length ``s`` m."""
        if len(self.path) < 2:
            return np.zeros(3)
        i = int(np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self.path) - 2))
        d = self.path[i + 1] - self.path[i]
        n = float(np.linalg.norm(d))
        return d / n if n > 0 else np.zeros(3)

    def project(self, p: np.ndarray, s_from: float, window_m: float = 3.0) -> float:
        """Arc length (m) of the point of the leg closest to ``p`` (3,), searched forward
        from ``s_from`` over ``window_m`` (progress along a path never goes back)."""
        if len(self.path) < 2:
            return 0.0
        lo = int(max(np.searchsorted(self._s, s_from, side="right") - 1, 0))
        hi = int(min(np.searchsorted(self._s, s_from + window_m, side="right"),
                     len(self.path) - 1))
        a, b = self.path[lo:hi], self.path[lo + 1:hi + 1]
        if len(a) == 0:
            return self.length_m
        d = b - a
        dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        u = np.clip(np.einsum("ij,ij->i", p - a, d) / dd, 0.0, 1.0)
        q = a + u[:, None] * d
        k = int(np.argmin(np.einsum("ij,ij->i", q - p, q - p)))
        return max(s_from, float(self._s[lo + k] + u[k] * math.sqrt(dd[k])))

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "start": self.path[0].tolist(),
                "end": self.path[-1].tolist(), "length_m": self.length_m,
                "hold_s": self.hold_s}


@dataclass(frozen=True, eq=False)
class Approach:
    """The plan of a flight's approach: where it starts and the legs to the orbit's start."""

    kind: ApproachKind
    start: np.ndarray
    legs: tuple[Leg, ...] = ()
    from_ground: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", ApproachKind(self.kind))
        object.__setattr__(self, "start", read_only(self.start))
        if self.start.shape != (3,):
            raise ValueError(f"start must have shape (3,), got {self.start.shape}")
        object.__setattr__(self, "legs", tuple(self.legs))
        if self.kind is ApproachKind.NONE and self.legs:
            raise ValueError("an approach of kind none has no legs")

    @property
    def length_m(self) -> float:
        """Distance the plan flies before the orbit, m."""
        return float(sum(leg.length_m for leg in self.legs))

    def sample_path(self, spacing_m: float = 0.1) -> np.ndarray:
        """Points (m, 3) along the legs at most ``spacing_m`` apart (for clearance checks)."""
        pts = [self.start.reshape(1, 3)]
        for leg in self.legs:
            n = max(2, math.ceil(leg.length_m / spacing_m) + 1)
            pts.append(np.array([leg.point_at(s) for s in np.linspace(0, leg.length_m, n)]))
        return np.vstack(pts)

    def to_dict(self) -> dict:
        """JSON-ready truth of the plan."""
        return {"kind": self.kind.value, "start": self.start.tolist(),
                "from_ground": self.from_ground, "length_m": self.length_m,
                "legs": [leg.to_dict() for leg in self.legs]}


def no_approach(task: OrbitTask) -> Approach:
    """The flight starts hovering on the orbit's start."""
    return Approach(ApproachKind.NONE, task.intended_point(0.0))


# ------------------------------------------------------------------------- drawing plans
def _outward(task: OrbitTask, p0: np.ndarray) -> np.ndarray:
    """Unit horizontal (world) direction from the object's axis out through ``p0``."""
    prim = task.primitive
    axis, base = prim.axis, prim.base_center
    foot = base + float(np.dot(p0 - base, axis)) * axis
    d = p0 - foot
    d[2] = 0.0
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        a = task.start_angle_rad
        return np.array([math.cos(a), math.sin(a), 0.0])
    return d / n


def _rot_z(v: np.ndarray, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _bezier(p0, p1, p2, p3, n: int = 60) -> np.ndarray:
    u = np.linspace(0.0, 1.0, n)[:, None]
    return ((1 - u) ** 3 * p0 + 3 * (1 - u) ** 2 * u * p1 + 3 * (1 - u) * u * u * p2
            + u ** 3 * p3)


def _clear(task: OrbitTask, approach: Approach, clearance_m: float) -> bool:
    pts = approach.sample_path(0.1)
    return bool(np.all(np.asarray(task.primitive.signed_distance(pts)) >= clearance_m))


def _climb(a: np.ndarray, b: np.ndarray) -> Leg:
    return Leg(LegKind.CLIMB, np.vstack([a, b]))


def _legs_from_ground(ground: np.ndarray, top: np.ndarray, hover_s: float) -> list[Leg]:
    legs = [_climb(ground, top)]
    if hover_s > 0.0:
        legs.append(Leg(LegKind.HOVER, top.reshape(1, 3), hover_s))
    return legs


def random_approach(
    rng: np.random.Generator | int,
    task: OrbitTask,
    kind: ApproachKind | str,
    *,
    vehicle_radius_m: float = 0.3,
    ground_z: float = 0.0,
    distance_range_m: tuple[float, float] = (3.0, 15.0),
    max_tries: int = 30,
) -> Approach:
    """A random plan of ``kind`` to the start of ``task`` (see :class:`ApproachKind`).

    Transits start ``distance_range_m`` (m) from the orbit's start, outward from the object
    within +-75 degrees, half of them on the ground (a take-off first); every path keeps
    ``vehicle_radius_m + APPROACH_CLEARANCE_M`` from the object. Raises ``ValueError`` if no
    such plan is found in ``max_tries`` draws.
    """
    kind = ApproachKind(kind)
    gen = np.random.default_rng(rng)
    p0 = task.intended_point(0.0)
    if kind is ApproachKind.NONE:
        return no_approach(task)
    clearance = vehicle_radius_m + APPROACH_CLEARANCE_M
    lo_d, hi_d = distance_range_m
    if not 0.0 < lo_d <= hi_d:
        raise ValueError(f"distance_range_m must satisfy 0 < low <= high, got {distance_range_m}")
    out = _outward(task, p0)
    tan = task.tangent(np.array([0.0]))[0]
    for _ in range(max_tries):
        hover_s = float(gen.uniform(0.5, 3.0)) if gen.uniform() < 0.5 else 0.0
        if kind is ApproachKind.HOVER:
            plan = Approach(kind, p0, (Leg(LegKind.HOVER, p0.reshape(1, 3),
                                           float(gen.uniform(2.0, 6.0))),))
        elif kind is ApproachKind.TAKEOFF:
            g = np.array([p0[0], p0[1], ground_z])
            plan = Approach(kind, g, tuple(_legs_from_ground(g, p0, hover_s)), from_ground=True)
        elif kind is ApproachKind.CENTRE:
            prim = task.primitive
            reach = float(np.max(np.atleast_1d(prim.half_extent_at(0.0))))
            if hasattr(prim, "size_x"):
                reach = math.hypot(0.5 * prim.size_x, 0.5 * prim.size_y)
            r_foot = reach + clearance + float(gen.uniform(0.5, 1.5))
            base = prim.base_center
            plan = None
            for extra in np.arange(0.0, 6.0, 0.25):
                g = np.array([base[0], base[1], ground_z]) + (r_foot + extra) * out
                top = np.array([g[0], g[1], p0[2]])
                legs = _legs_from_ground(g, top, hover_s)
                legs.append(Leg(LegKind.TRANSIT, np.vstack([top, p0])))
                cand = Approach(kind, g, tuple(legs), from_ground=True)
                if _clear(task, cand, clearance):
                    plan = cand
                    break
            if plan is None:
                continue
        else:
            d = float(gen.uniform(lo_d, hi_d))
            direction = _rot_z(out, float(gen.uniform(-1.0, 1.0)) * math.radians(75.0))
            from_ground = bool(gen.uniform() < 0.5)
            z_s = float(gen.uniform(max(ground_z + 0.8, p0[2] - 3.0), p0[2] + 3.0))
            s = p0 + d * direction
            s[2] = z_s
            legs = []
            start = s
            if from_ground:
                start = np.array([s[0], s[1], ground_z])
                legs += _legs_from_ground(start, s, hover_s)
            elif hover_s > 0.0:
                legs.append(Leg(LegKind.HOVER, s.reshape(1, 3), hover_s))
            if kind is ApproachKind.STRAIGHT:
                path = np.vstack([s, p0])
            else:
                to_p0 = (p0 - s) / max(float(np.linalg.norm(p0 - s)), 1e-9)
                bend = float(gen.choice([-1.0, 1.0])) * math.radians(float(gen.uniform(20, 70)))
                c1 = s + 0.4 * d * _rot_z(to_p0, bend)
                c2 = p0 - 0.4 * d * tan
                path = _bezier(s, c1, c2, p0)
            legs.append(Leg(LegKind.TRANSIT, path))
            plan = Approach(kind, start, tuple(legs), from_ground=from_ground)
        if _clear(task, plan, clearance):
            return plan
    raise ValueError(f"no {kind.value} approach to this task keeps {clearance:.2f} m from "
                     f"the object in {max_tries} draws")


# ------------------------------------------------------------------------- the reference
class Phase(StrEnum):
    APPROACH = "approach"
    ORBIT = "orbit"
    DONE = "done"


@dataclass(frozen=True)
class Reference:
    """What an operator aims at now.

    Parameters
    ----------
    phase : approach, orbit or done.
    leg : the approach leg's kind (``None`` on the orbit).
    target : (3,) world point to be at now, m.
    direction : (3,) unit direction of travel along the path there (zero when holding).
    remaining_m : distance left to the end of the leg (0 on the orbit), m.
    """

    phase: Phase
    leg: LegKind | None
    target: np.ndarray
    direction: np.ndarray
    remaining_m: float


class Mission:
    """Streaming progress through an approach and then the orbit of ``task``.

    :meth:`update` takes the position the operator believes the vehicle is at and returns
    the :class:`Reference`: on a path leg, the closest point of the leg (progress never goes
    back) and the direction to a carrot ``carrot_m`` ahead of it. A path leg is done within ``arrive_m`` of its end, a hover
    after its ``hold_s``; once the last leg is done the orbit begins (``orbit_start_t``) and
    the progress is the angle travelled about the object's axis; it is done at
    ``task.total_angle_rad + finish_margin_rad``.
    """

    def __init__(self, task: OrbitTask, approach: Approach, arrive_m: float = 0.35,
                 finish_margin_rad: float = 0.0, carrot_m: float = 1.0) -> None:
        if not isinstance(task, OrbitTask):
            raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
        if not isinstance(approach, Approach):
            raise ValueError(f"approach must be an Approach, got {type(approach).__name__}")
        if not (math.isfinite(arrive_m) and arrive_m > 0.0):
            raise ValueError(f"arrive_m must be > 0, got {arrive_m!r}")
        self.task = task
        self.approach = approach
        self.arrive_m = float(arrive_m)
        self.carrot_m = float(carrot_m)
        self.finish_rad = task.total_angle_rad + float(finish_margin_rad)
        pose = task.primitive.pose
        self._rot = pose.rotation
        self._origin = pose.position
        pts = task.local_point(np.array([-1e-3, 1e-3]))
        self._m_per_rad = float(np.linalg.norm(pts[1] - pts[0])) / 2e-3
        self.reset()

    def reset(self) -> None:
        self.leg_index = 0
        self._s = 0.0
        self._hold_from: float | None = None
        self.orbit_start_t: float | None = None
        self.phi: float | None = None
        self._theta_last = 0.0
        if not self.approach.legs:
            self.orbit_start_t = -math.inf  # on the orbit from the first sample

    @property
    def phase(self) -> Phase:
        if self.phi is not None and self.phi >= self.finish_rad:
            return Phase.DONE
        return Phase.ORBIT if self.orbit_start_t is not None else Phase.APPROACH

    def local(self, p: np.ndarray) -> np.ndarray:
        """Local-frame coordinates (3,) of world point ``p``."""
        return (np.asarray(p, dtype=float) - self._origin) @ self._rot

    def _theta(self, p: np.ndarray) -> float:
        q = self.local(p)
        return math.atan2(q[1], q[0])

    def orbit_point(self, phi: float, standoff_m: float | None = None,
                    height_offset_m: float = 0.0) -> np.ndarray:
        """World point (3,) of the (perhaps mis-judged) orbit at travelled angle ``phi``."""
        s = self.task.standoff_m if standoff_m is None else max(0.1, standoff_m)
        q = self.task.local_point_scalar(phi, s, height_offset_m)
        return self._rot @ np.asarray(q) + self._origin

    def orbit_tangent(self, phi: float, standoff_m: float | None = None,
                      height_offset_m: float = 0.0) -> np.ndarray:
        """Unit world tangent (3,) of the orbit at ``phi`` in the travel sense."""
        d = 1e-3
        a = self.orbit_point(phi - d, standoff_m, height_offset_m)
        b = self.orbit_point(phi + d, standoff_m, height_offset_m)
        v = b - a
        return v / max(float(np.linalg.norm(v)), 1e-12)

    @property
    def metres_per_rad(self) -> float:
        """Path length per radian of the orbit near its start, m."""
        return self._m_per_rad

    def update(self, t: float, p: np.ndarray) -> Reference:
        """Advance with the believed position ``p`` (3,) m at time ``t`` s."""
        p = np.asarray(p, dtype=float)
        legs = self.approach.legs
        while self.orbit_start_t is None:
            leg = legs[self.leg_index]
            done = False
            if leg.kind is LegKind.HOVER:
                if self._hold_from is None:
                    self._hold_from = t
                done = t - self._hold_from >= leg.hold_s
            else:
                self._s = leg.project(p, self._s)
                done = float(np.linalg.norm(leg.end - p)) <= self.arrive_m
            if not done:
                break
            self.leg_index += 1
            self._s = 0.0
            self._hold_from = None
            if self.leg_index >= len(legs):
                self.orbit_start_t = t
        if self.orbit_start_t is None:
            leg = legs[self.leg_index]
            if leg.kind is LegKind.HOVER:
                return Reference(Phase.APPROACH, leg.kind, leg.end, np.zeros(3), 0.0)
            # Pure pursuit: head for a carrot up to ``carrot_m`` ahead along the leg, so
            # that the end itself is homed on.
            carrot = leg.point_at(self._s + self.carrot_m) - p
            dist = float(np.linalg.norm(carrot))
            direction = carrot / dist if dist > 1e-6 else leg.tangent_at(self._s)
            remaining = max(leg.length_m - self._s, float(np.linalg.norm(leg.end - p)))
            return Reference(Phase.APPROACH, leg.kind, leg.point_at(self._s), direction,
                             remaining)
        theta = self._theta(p)
        if self.phi is None:
            rel = self.task.direction * (theta - self.task.start_angle_rad)
            self.phi = wrap_mod(rel)
        else:
            dth = wrap_mod(theta - self._theta_last)
            self.phi += self.task.direction * dth
        self._theta_last = theta
        phi = max(self.phi, 0.0)
        phase = Phase.DONE if self.phi >= self.finish_rad else Phase.ORBIT
        return Reference(phase, None, self.orbit_point(phi), self.orbit_tangent(phi), 0.0)
