"""Trajectory following with velocity commands: the autopilot that flies a completion.

The thesis hands its synthesized trajectory to the AR.Drone's PID controller (§3.1.6). Here a
velocity-commanded vehicle follows a timed path (:class:`Trajectory`) with

* **progress, not a clock**: the reference is the closest point of the path to the vehicle,
  searched in a window ahead of the previous one (``search_ahead_m``) and never moving back,
  so a vehicle that fell behind (gust, slow start) is not made to chase a point that ran
  away from it, and a path that crosses itself is followed in order;
* **feed-forward** the path's timed velocity taken ``lookahead_s`` further along (default:
  the vehicle's response lag, ``tau_h + tau_tilt``), so the lag does not make it cut inside
  curves;
* **feedback** on the cross-track error ``kp (q - p)`` plus damping of the cross-track
  velocity ``-kd v_perp``;
* **limits**: speed clipped to the vehicle's (and ``max_speed_mps``); the command slews at
  most ``max_accel_mps2`` horizontally and ``max_vertical_accel_mps2`` vertically from the
  last one, and the first "last command" is the vehicle's current velocity, so the hand-over
  starts without a jolt;
* **the end**: the speed is capped at ``sqrt(2 a_stop L)`` for the remaining length ``L``, so
  it slows down over the last metres, then holds the end point (a gentle position hold) and
  reports :attr:`AutopilotStatus.FINISHED` instead of flying off on the last tangent.

Yaw: ``"face_axis"`` (default when the trajectory knows its orbit axis, as completions of a
fit do) turns the nose, hence the front camera, towards the axis so the pilot watches the
object being orbited; ``"face_travel"`` looks along the path; ``"hold"`` keeps the heading.

Frames: world ENU for the path and the state; commands are body-frame ``cmd_vel``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from autocomplete3d.geometry.arc import (
    arc_from_segments,
    cumulative_arc_length,
    segment_lengths,
    unit_tangents,
)
from autocomplete3d.geometry.frames import wrap_angle
from autocomplete3d.types import check_times
from autocomplete3d.vehicle import (
    Command,
    VehicleParams,
    VehicleState,
    command_from_world_velocity,
)

__all__ = [
    "Trajectory",
    "path_curvature",
    "cruise_speeds",
    "AutopilotConfig",
    "AutopilotStatus",
    "AutopilotStep",
    "Autopilot",
    "YAW_MODES",
]

YAW_MODES = ("face_axis", "face_travel", "hold")


def _frozen(a: Any, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(f"{name} must have shape (m{''.join(f', {k}' for k in shape_tail)}), "
                         f"got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed path to follow; arrays are read-only.

    Parameters
    ----------
    t : (m,) s, strictly increasing.
    positions : (m, 3) world m; consecutive points distinct.
    velocities : (m, 3) world m/s, the timed velocity along the path.
    axis_point, axis : (3,) a point on and the unit direction of the orbit axis, or ``None``.
    """

    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    axis_point: np.ndarray | None = None
    axis: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = check_times(self.t).copy()
        t.flags.writeable = False
        object.__setattr__(self, "t", t)
        for name in ("positions", "velocities"):
            arr = _frozen(getattr(self, name), (3,), name)
            if len(arr) != len(t):
                raise ValueError(f"{name} has {len(arr)} rows but t has {len(t)}")
            object.__setattr__(self, name, arr)
        seg = segment_lengths(self.positions)
        if np.any(seg <= 0.0):
            raise ValueError(f"positions {int(np.argmax(seg <= 0.0)) + 1} repeats the one before")
        cum = arc_from_segments(seg)
        cum.flags.writeable = False
        object.__setattr__(self, "arc_length", cum)
        if (self.axis is None) != (self.axis_point is None):
            raise ValueError("axis and axis_point must both be given or both be None")
        if self.axis is not None:
            a = np.array(self.axis, dtype=float)
            n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
            if not (math.isfinite(n) and n > 0.0):
                raise ValueError(f"axis must be a non-zero finite (3,) vector, got {self.axis!r}")
            a = a / n
            a.flags.writeable = False
            object.__setattr__(self, "axis", a)
            q = _frozen(np.reshape(self.axis_point, (1, 3)), (3,), "axis_point")[0]
            object.__setattr__(self, "axis_point", q)

    arc_length: np.ndarray = None  # type: ignore[assignment]  # set in __post_init__

    @property
    def length_m(self) -> float:
        """Length of the path, m."""
        return float(self.arc_length[-1])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last point, s."""
        return float(self.t[-1] - self.t[0])

    @staticmethod
    def from_path(positions: Any, speed_mps: float, t0: float = 0.0,
                  axis_point: Any = None, axis: Any = None) -> Trajectory:
        """Time a path (m, 3) m at constant ``speed_mps`` starting at ``t0`` s; repeated points
        are dropped; velocities are along the central-difference tangent."""
        p = _frozen(positions, (3,), "positions")
        v = float(speed_mps)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"speed_mps must be > 0, got {speed_mps!r}")
        seg = segment_lengths(p)
        p = p[np.concatenate([[True], seg > 1e-9])]
        if len(p) < 2:
            raise ValueError("the path has no length: it needs at least two distinct points")
        cum = cumulative_arc_length(p)
        tangent = unit_tangents(p, cum)
        return Trajectory(t=float(t0) + cum / v, positions=p, velocities=v * tangent,
                          axis_point=axis_point, axis=axis)

    @staticmethod
    def from_speeds(positions: Any, speeds_mps: Any, t0: float = 0.0,
                    axis_point: Any = None, axis: Any = None) -> Trajectory:
        """Time a path (m, 3) m with a speed (m,) m/s > 0 at each point (trapezoid in
        distance), starting at ``t0`` s; velocities along the central-difference tangent."""
        p = _frozen(positions, (3,), "positions")
        v = np.asarray(speeds_mps, dtype=float).reshape(-1)
        if len(v) != len(p) or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
            raise ValueError(f"speeds_mps must be {len(p)} finite speeds > 0")
        seg = segment_lengths(p)
        keep = np.concatenate([[True], seg > 1e-9])
        p, v = p[keep], v[keep]
        if len(p) < 2:
            raise ValueError("the path has no length: it needs at least two distinct points")
        cum = cumulative_arc_length(p)
        dt = np.diff(cum) / (0.5 * (v[:-1] + v[1:]))
        tangent = unit_tangents(p, cum)
        return Trajectory(t=float(t0) + np.concatenate([[0.0], np.cumsum(dt)]), positions=p,
                          velocities=v[:, None] * tangent, axis_point=axis_point, axis=axis)

    @staticmethod
    def from_completion(completion: Any, axis_point: Any = None, axis: Any = None) -> Trajectory:
        """A trajectory from anything with ``t`` (m,), ``positions`` and ``velocities`` (m, 3)
        (a :class:`~autocomplete3d.complete.Completion`); the axis defaults to its fit's."""
        if axis is None:
            params = getattr(getattr(completion, "fit", None), "params", None)
            if params is not None:
                axis, axis_point = params.axis, params.translation
        return Trajectory(t=completion.t, positions=completion.positions,
                          velocities=completion.velocities, axis_point=axis_point, axis=axis)

    def retimed(self, positions: Any, max_lateral_accel_mps2: float | None = None) -> Trajectory:
        """The same speed profile (by fraction of the length) along new ``positions`` (m, 3),
        e.g. after a safety adjustment; starts at the same time, keeps the axis. With
        ``max_lateral_accel_mps2`` the speed is also capped where the new path bends more
        (``v^2 kappa <= a``)."""
        p = _frozen(positions, (3,), "positions")
        seg = segment_lengths(p)
        p = p[np.concatenate([[True], seg > 1e-9])]
        if len(p) < 2:
            raise ValueError("the new path has no length")
        cum = cumulative_arc_length(p)
        old_speed = np.linalg.norm(self.velocities, axis=1)
        frac_old = self.arc_length / max(self.length_m, 1e-12)
        speed = np.maximum(np.interp(cum / cum[-1], frac_old, old_speed), 0.05)
        if max_lateral_accel_mps2 is not None:
            speed = np.maximum(np.minimum(speed, curve_speed_limit(p, max_lateral_accel_mps2)),
                               0.05)
        dt = np.diff(cum) / (0.5 * (speed[:-1] + speed[1:]))
        tangent = unit_tangents(p, cum)
        return Trajectory(t=self.t[0] + np.concatenate([[0.0], np.cumsum(dt)]), positions=p,
                          velocities=speed[:, None] * tangent, axis_point=self.axis_point,
                          axis=self.axis)

    def at_arc(self, s: float) -> tuple[np.ndarray, np.ndarray, int]:
        """Position (3,) and velocity (3,) at arc length ``s`` m (clamped), and the segment."""
        cum = self.arc_length
        s = min(max(float(s), 0.0), float(cum[-1]))
        i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(cum) - 2)
        f = (s - cum[i]) / (cum[i + 1] - cum[i])
        p = self.positions[i] + f * (self.positions[i + 1] - self.positions[i])
        v = self.velocities[i] + f * (self.velocities[i + 1] - self.velocities[i])
        return p, v, i


def path_curvature(positions: Any, smooth_m: float = 0.5) -> np.ndarray:
    """(m,) curvature (1/m) of a polyline (m, 3) m: the turn of its unit tangent per metre,
    averaged over a window of about ``smooth_m`` of path (a 0.1 m sampling of a fitted curve
    has no noise to speak of, but a discrete tangent still jitters at the ends)."""
    p = _frozen(positions, (3,), "positions")
    if len(p) < 3:
        return np.zeros(len(p))
    seg = segment_lengths(p)
    cum = arc_from_segments(seg)
    tan = unit_tangents(p, cum)
    dtan = np.gradient(tan, cum, axis=0)
    kappa = np.linalg.norm(dtan, axis=1)
    h = max(float(np.median(seg)), 1e-6)
    w = max(1, int(round(smooth_m / h)))
    if w > 1 and len(kappa) > w:
        kernel = np.ones(w) / w
        kappa = np.convolve(np.pad(kappa, (w // 2, w - 1 - w // 2), mode="edge"), kernel,
                            mode="valid")
    return kappa


def curve_speed_limit(positions: Any, max_lateral_accel_mps2: float) -> np.ndarray:
    """(m,) highest speed (m/s) at each point of a path (m, 3) m with ``v^2 kappa <= a``."""
    kappa = path_curvature(positions)
    return np.sqrt(float(max_lateral_accel_mps2) / np.maximum(kappa, 1e-9))


def cruise_speeds(positions: Any, cruise_mps: float, max_lateral_accel_mps2: float,
                  max_accel_mps2: float, v_start_mps: float, *,
                  max_vertical_speed_mps: float = math.inf, min_speed_mps: float = 0.3
                  ) -> np.ndarray:
    """(m,) speed (m/s) at each point of a path (m, 3) m for a cruise along it.

    At most ``cruise_mps``; at most ``sqrt(a_lat / kappa)`` where the path curves (so
    ``v^2 kappa <= max_lateral_accel_mps2``); climbing no faster than
    ``max_vertical_speed_mps``; starting at ``v_start_mps`` (the vehicle's speed at the
    hand-over) and changing speed at most ``max_accel_mps2`` (``v dv/ds <= a``), down to a stop
    at the end; never below ``min_speed_mps`` (the autopilot stops on its own at the end).
    """
    p = _frozen(positions, (3,), "positions")
    for name, v in (("cruise_mps", cruise_mps), ("max_lateral_accel_mps2", max_lateral_accel_mps2),
                    ("max_accel_mps2", max_accel_mps2), ("max_vertical_speed_mps",
                                                         max_vertical_speed_mps)):
        if not (float(v) > 0.0):
            raise ValueError(f"{name} must be > 0, got {v!r}")
    v_lim = np.full(len(p), float(cruise_mps))
    v_lim = np.minimum(v_lim, curve_speed_limit(p, max_lateral_accel_mps2))
    if math.isfinite(max_vertical_speed_mps) and len(p) >= 2:
        tan = unit_tangents(p, cumulative_arc_length(p))
        v_lim = np.minimum(v_lim, float(max_vertical_speed_mps) / np.maximum(np.abs(tan[:, 2]),
                                                                              1e-9))
    ds = segment_lengths(p)
    a2 = 2.0 * float(max_accel_mps2)
    v = v_lim.copy()
    v[0] = min(v[0], max(float(v_start_mps), min_speed_mps))
    for i in range(1, len(v)):  # accelerate no faster than a
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + a2 * ds[i - 1]))
    v[-1] = 0.0
    for i in range(len(v) - 2, -1, -1):  # brake no harder than a
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + a2 * ds[i]))
    return np.maximum(v, float(min_speed_mps))


class AutopilotStatus(StrEnum):
    """What the autopilot is doing; the values are readable sentences."""

    IDLE = "no trajectory to follow"
    TRACKING = "following the completion"
    STOPPING = "slowing down for the end of the completion"
    FINISHED = "reached the end of the completion and is hovering there"
    LOST = "fell too far off the completion and stopped to hover"


@dataclass(frozen=True)
class AutopilotConfig:
    """Gains and limits of :class:`Autopilot` (SI units).

    Parameters
    ----------
    kp_per_s : cross-track position gain, (m/s)/m.
    kd : cross-track velocity damping (dimensionless).
    lookahead_s : feed-forward lookahead, s; ``None`` = the vehicle's response lag.
    search_ahead_m : how far ahead of the last reference the closest point is searched, m.
    max_speed_mps : speed cap, m/s (also capped by the vehicle's limits).
    max_accel_mps2 : horizontal slew limit of the command, m/s^2.
    max_vertical_accel_mps2 : vertical slew limit of the command, m/s^2.
    stop_decel_mps2 : deceleration planned for the end of the path, m/s^2.
    finish_radius_m : within this of the end point (and slower than ``finish_speed_mps``)
        the completion is finished.
    finish_speed_mps : see ``finish_radius_m``.
    hold_gain_per_s : position-hold gain at the end, (m/s)/m.
    max_cross_track_m : farther than this from the path, the autopilot gives up (LOST).
    yaw_mode : one of :data:`YAW_MODES`; ``"face_axis"`` falls back to ``"face_travel"`` for
        a trajectory without an axis.
    yaw_gain_per_s : yaw rate per rad of heading error, 1/s.
    """

    kp_per_s: float = 1.2
    kd: float = 0.3
    lookahead_s: float | None = None
    search_ahead_m: float = 3.0
    max_speed_mps: float = 2.0
    max_accel_mps2: float = 1.0
    max_vertical_accel_mps2: float = 1.0
    stop_decel_mps2: float = 0.4
    finish_radius_m: float = 0.5
    finish_speed_mps: float = 0.25
    hold_gain_per_s: float = 0.8
    max_cross_track_m: float = 4.0
    yaw_mode: str = "face_axis"
    yaw_gain_per_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("kp_per_s", "search_ahead_m", "max_speed_mps", "max_accel_mps2",
                     "max_vertical_accel_mps2", "stop_decel_mps2", "finish_radius_m",
                     "finish_speed_mps", "hold_gain_per_s", "max_cross_track_m",
                     "yaw_gain_per_s"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        kd = float(self.kd)
        if not (math.isfinite(kd) and kd >= 0.0):
            raise ValueError(f"kd must be finite and >= 0, got {self.kd!r}")
        object.__setattr__(self, "kd", kd)
        if self.lookahead_s is not None:
            la = float(self.lookahead_s)
            if not (math.isfinite(la) and la >= 0.0):
                raise ValueError(f"lookahead_s must be >= 0 or None, got {self.lookahead_s!r}")
            object.__setattr__(self, "lookahead_s", la)
        if self.yaw_mode not in YAW_MODES:
            raise ValueError(f"yaw_mode must be one of {YAW_MODES}, got {self.yaw_mode!r}")


@dataclass(frozen=True)
class AutopilotStep:
    """One step of the autopilot.

    Parameters
    ----------
    command : the body-frame command to send.
    status : :class:`AutopilotStatus`.
    progress : fraction of the path's length covered, in [0, 1].
    cross_track_m : distance from the vehicle to its reference point on the path, m.
    reference : (3,) the reference point, m.
    """

    command: Command
    status: AutopilotStatus
    progress: float
    cross_track_m: float
    reference: tuple[float, float, float]


class Autopilot:
    """Streaming trajectory follower: :meth:`start` with a trajectory, then :meth:`step`.

    Parameters
    ----------
    vehicle_params : the vehicle's limits and response lag.
    config : gains and limits; defaults if ``None``.
    """

    def __init__(self, vehicle_params: VehicleParams, config: AutopilotConfig | None = None
                 ) -> None:
        if not isinstance(vehicle_params, VehicleParams):
            raise ValueError(
                f"vehicle_params must be a VehicleParams, got {type(vehicle_params).__name__}")
        config = AutopilotConfig() if config is None else config
        if not isinstance(config, AutopilotConfig):
            raise ValueError(f"config must be an AutopilotConfig, got {type(config).__name__}")
        self.params = vehicle_params
        self.config = config
        vp = vehicle_params
        self.lookahead_s = (vp.horizontal_time_constant_s + vp.tilt_time_constant_s
                            if config.lookahead_s is None else config.lookahead_s)
        self._vmax_h = min(config.max_speed_mps, vp.max_horizontal_speed_mps)
        self._vmax_z = min(config.max_speed_mps, vp.max_vertical_speed_mps)
        self.reset()

    def reset(self) -> None:
        """Drop the trajectory: back to IDLE."""
        self.trajectory: Trajectory | None = None
        self.status = AutopilotStatus.IDLE
        self._s = 0.0
        self._seg = 0
        self._last_v: np.ndarray | None = None
        self._last_t: float | None = None
        self._hold: np.ndarray | None = None

    @property
    def finished(self) -> bool:
        """True once the end is reached (or the autopilot gave up) and it hovers."""
        return self.status in (AutopilotStatus.FINISHED, AutopilotStatus.LOST)

    @property
    def active(self) -> bool:
        """True while following a trajectory (TRACKING or STOPPING)."""
        return self.status in (AutopilotStatus.TRACKING, AutopilotStatus.STOPPING)

    def start(self, trajectory: Trajectory, state: VehicleState) -> None:
        """Begin following ``trajectory`` from the vehicle's ``state`` (its velocity is the
        first command, so there is no jolt)."""
        if not isinstance(trajectory, Trajectory):
            raise ValueError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
        self.reset()
        self.trajectory = trajectory
        self.status = AutopilotStatus.TRACKING
        self._last_v = np.array(state.velocity, dtype=float)
        self._last_t = float(state.t)
        # Start from the closest point of the first stretch of the path.
        self._s, self._seg = 0.0, 0
        self._s, self._seg, _ = self._closest(np.asarray(state.position, dtype=float))

    def _closest(self, p: np.ndarray) -> tuple[float, int, np.ndarray]:
        """Closest point of the path to ``p`` in the window ahead of the last reference."""
        tr = self.trajectory
        cum = tr.arc_length
        i0 = self._seg
        i1 = min(int(np.searchsorted(cum, self._s + self.config.search_ahead_m, side="right")),
                 len(cum) - 1)
        i1 = max(i1, i0 + 1)
        a = tr.positions[i0:i1]
        d = tr.positions[i0 + 1:i1 + 1] - a
        ll = np.einsum("ij,ij->i", d, d)
        f = np.clip(np.einsum("ij,ij->i", p - a, d) / ll, 0.0, 1.0)
        q = a + f[:, None] * d
        k = int(np.argmin(np.einsum("ij,ij->i", q - p, q - p)))
        seg = i0 + k
        s = float(cum[seg] + f[k] * math.sqrt(ll[k]))
        if s < self._s:  # progress never goes back
            s, seg = self._s, self._seg
            q_s = tr.at_arc(s)[0]
            return s, seg, q_s
        return s, seg, q[k]

    def _slew(self, v_des: np.ndarray, dt: float) -> np.ndarray:
        last = self._last_v
        dh = v_des[:2] - last[:2]
        nh = float(np.hypot(dh[0], dh[1]))
        lim = self.config.max_accel_mps2 * dt
        if nh > lim:
            dh *= lim / nh
        dz = min(max(v_des[2] - last[2], -self.config.max_vertical_accel_mps2 * dt),
                 self.config.max_vertical_accel_mps2 * dt)
        return np.array([last[0] + dh[0], last[1] + dh[1], last[2] + dz])

    def _clip(self, v: np.ndarray) -> np.ndarray:
        h = float(np.hypot(v[0], v[1]))
        if h > self._vmax_h:
            v[:2] *= self._vmax_h / h
        v[2] = min(max(v[2], -self._vmax_z), self._vmax_z)
        return v

    def _yaw_rate(self, state: VehicleState, v_cmd: np.ndarray, ref: np.ndarray) -> float:
        tr, cfg = self.trajectory, self.config
        mode = cfg.yaw_mode
        if mode == "face_axis" and tr.axis is None:
            mode = "face_travel"
        p = np.asarray(state.position, dtype=float)
        if mode == "hold":
            return 0.0
        if mode == "face_axis":
            rel = p - tr.axis_point
            to_axis = -(rel - float(np.dot(rel, tr.axis)) * tr.axis)
            if math.hypot(to_axis[0], to_axis[1]) < 0.2:
                return 0.0
            goal = math.atan2(to_axis[1], to_axis[0])
        else:
            if math.hypot(v_cmd[0], v_cmd[1]) < 0.2:
                return 0.0
            goal = math.atan2(v_cmd[1], v_cmd[0])
        r = cfg.yaw_gain_per_s * wrap_angle(goal - state.yaw)
        lim = self.params.max_yaw_rate_radps
        return min(max(r, -lim), lim)

    def step(self, t: float, state: VehicleState) -> AutopilotStep:
        """The command at time ``t`` s for the vehicle's ``state``.

        Raises ``ValueError`` before :meth:`start`. Once finished it holds the end point.
        """
        if self.trajectory is None:
            raise ValueError("the autopilot has no trajectory: call start() first")
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        dt = t - self._last_t if self._last_t is not None else 0.0
        dt = min(max(dt, 0.0), 0.5)
        self._last_t = t
        tr, cfg = self.trajectory, self.config
        p = np.asarray(state.position, dtype=float)
        v = np.asarray(state.velocity, dtype=float)

        if self.finished:
            return self._hold_step(state, dt)

        self._s, self._seg, q = self._closest(p)
        err = q - p
        cross = float(np.linalg.norm(err))
        remaining = tr.length_m - self._s
        end = tr.positions[-1]
        to_end = float(np.linalg.norm(end - p))
        if cross > cfg.max_cross_track_m:
            self.status = AutopilotStatus.LOST
            self._hold = p.copy()
            return self._hold_step(state, dt)
        if (to_end < cfg.finish_radius_m and remaining < cfg.finish_radius_m
                and float(np.linalg.norm(v)) < cfg.finish_speed_mps):
            self.status = AutopilotStatus.FINISHED
            self._hold = end.copy()
            return self._hold_step(state, dt)

        # Feed-forward: the timed velocity a lag ahead along the path.
        speed_here = float(np.linalg.norm(tr.at_arc(self._s)[1]))
        _, v_ff, _ = tr.at_arc(self._s + max(speed_here, 0.1) * self.lookahead_s)
        _, _, seg = tr.at_arc(self._s)
        tangent = tr.positions[seg + 1] - tr.positions[seg]
        tangent /= float(np.linalg.norm(tangent))
        v_perp = v - float(np.dot(v, tangent)) * tangent
        v_des = v_ff + cfg.kp_per_s * err - cfg.kd * v_perp
        # Slow down for the end: v <= sqrt(2 a L) along the path, L the remaining length.
        v_stop = math.sqrt(2.0 * cfg.stop_decel_mps2 * max(remaining, 0.0))
        along = float(np.dot(v_des, tangent))
        if along > v_stop:
            v_des = v_des - (along - v_stop) * tangent
            self.status = AutopilotStatus.STOPPING
        if remaining < cfg.finish_radius_m:
            # Close to the end: steer onto the end point itself and settle there.
            v_des = cfg.hold_gain_per_s * (end - p)
            self.status = AutopilotStatus.STOPPING
        v_cmd = self._slew(self._clip(v_des), dt)
        self._last_v = v_cmd
        cmd = command_from_world_velocity(v_cmd, state.yaw, self._yaw_rate(state, v_cmd, q))
        return AutopilotStep(cmd, self.status, self.progress, cross, tuple(q.tolist()))

    def _hold_step(self, state: VehicleState, dt: float) -> AutopilotStep:
        p = np.asarray(state.position, dtype=float)
        hold = self._hold
        v_cmd = self._slew(self._clip(self.config.hold_gain_per_s * (hold - p)), dt)
        self._last_v = v_cmd
        cmd = command_from_world_velocity(v_cmd, state.yaw, 0.0)
        return AutopilotStep(cmd, self.status, self.progress, float(np.linalg.norm(hold - p)),
                             tuple(hold.tolist()))

    @property
    def progress(self) -> float:
        """Fraction of the path's length covered, in [0, 1] (0 without a trajectory)."""
        if self.trajectory is None:
            return 0.0
        return min(1.0, self._s / max(self.trajectory.length_m, 1e-12))
