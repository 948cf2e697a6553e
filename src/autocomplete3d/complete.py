"""Completion of a fitted partial motion: the rest of the orbit, as positions and as a timed
trajectory for the autopilot.

The completion continues the fitted helix from the end of the partial motion in the same
direction of travel and with the same climb (``s`` from 0 to ``2 pi * revolutions``). It starts
exactly at the vehicle's current position: the offset between the vehicle and the fitted curve
is faded out with a smoothstep over the first ``blend_rad`` of travel (zero slope at both ends,
so neither the position nor the direction jumps). Positions are resampled at an arc spacing
<= ``spacing_m`` and timed at the pilot's current speed.

A partial motion that begins with the flight to the object (a take-off, a climb, a transit)
is fitted from where the orbit begins (:func:`autocomplete3d.segment.orbit_span_from_positions`):
the approach is not part of the orbit the pilot means to fly. The completion says where
(``orbit_from``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from autocomplete3d.geometry.fit import DEFAULT_CONE_MODEL, MIN_POINTS, FitResult, fit_helix
from autocomplete3d.geometry.helices import TWO_PI, resample_polyline
from autocomplete3d.segment import SegmentConfig, orbit_span_from_positions
from autocomplete3d.types import Shape

#: Window (s) over which the pilot's current speed is measured.
SPEED_WINDOW_S = 1.0
#: Speeds below this (m/s) are hovering: the fitted orbit speed is used instead.
MIN_SPEED_MPS = 0.05


@dataclass(frozen=True, eq=False)
class Completion:
    """The rest of an orbit.

    positions : (m, 3) m, consecutive arc gaps <= ``spacing_m``; ``positions[0]`` is the
        vehicle's current position.
    t : (m,) s, from the last sample time, at ``speed_mps``.
    velocities : (m, 3) m/s, tangent to the path at ``speed_mps``.
    fit : the :class:`FitResult` the completion follows.
    revolutions : number of revolutions round the axis.  speed_mps : m/s.
    orbit_from : index of the partial motion's sample the fit began at (0: all of it was
        fitted; later: what came before was the flight to the object).
    """

    positions: np.ndarray
    t: np.ndarray
    velocities: np.ndarray
    fit: FitResult
    revolutions: float
    speed_mps: float
    spacing_m: float
    orbit_from: int = 0

    def __post_init__(self) -> None:
        m = len(self.positions)
        if self.positions.shape != (m, 3) or self.velocities.shape != (m, 3) or self.t.shape != (m,):
            raise ValueError("positions, velocities (m, 3) and t (m,) must agree in length")
        if m < 2:
            raise ValueError(f"a completion needs at least 2 points, got {m}")

    @property
    def reliable(self) -> bool:
        """Whether the fit it follows is reliable (see ``fit.reason``)."""
        return self.fit.reliable


def current_speed(t: np.ndarray, positions: np.ndarray, window_s: float = SPEED_WINDOW_S) -> float:
    """Pilot's speed (m/s) over the last ``window_s``: norm of a line fit of position on time.

    A regression slope rather than a path length: noise adds to a path length, not to a slope.
    """
    sel = t >= t[-1] - window_s
    if np.count_nonzero(sel) < 3:
        sel = np.zeros(len(t), dtype=bool)
        sel[-3:] = True
    tt = t[sel] - t[sel].mean()
    xx = positions[sel] - positions[sel].mean(axis=0)
    v = (tt @ xx) / float(tt @ tt)
    return float(np.linalg.norm(v))


def _smoothstep_fade(x: np.ndarray) -> np.ndarray:
    """1 at 0, 0 from 1 on, zero slope at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return 1.0 - x * x * (3.0 - 2.0 * x)


def completion_from_fit(
    fit: FitResult,
    current_position: np.ndarray,
    speed_mps: float,
    t_now: float,
    *,
    revolutions: float = 1.0,
    spacing_m: float = 0.1,
    blend_rad: float = math.pi / 4,
) -> Completion:
    """Complete ``fit`` from ``current_position`` (3,) m at ``speed_mps`` from time ``t_now``."""
    if not (math.isfinite(revolutions) and revolutions > 0):
        raise ValueError(f"revolutions must be > 0, got {revolutions!r}")
    if revolutions > 100:
        raise ValueError(f"revolutions must be <= 100, got {revolutions!r}")
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise ValueError(f"spacing_m must be > 0, got {spacing_m!r}")
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise ValueError(f"speed_mps must be > 0, got {speed_mps!r}")
    if not (math.isfinite(blend_rad) and blend_rad > 0):
        raise ValueError(f"blend_rad must be > 0, got {blend_rad!r}")
    p0 = np.asarray(current_position, dtype=float)
    if p0.shape != (3,) or not np.all(np.isfinite(p0)):
        raise ValueError(f"current_position must be a finite (3,) vector, got {current_position!r}")
    params = fit.params
    s_end = TWO_PI * revolutions
    length = TWO_PI * revolutions * max(params.size_m, 0.1) * 1.5 + abs(params.pitch_m_per_rad) * s_end
    n_dense = int(min(max(6 * length / spacing_m, 512), 400_000))
    s = np.linspace(0.0, s_end, n_dense + 1)
    curve = params.points(s)
    offset = p0 - curve[0]
    dense = curve + _smoothstep_fade(s / min(blend_rad, s_end))[:, None] * offset
    pos = resample_polyline(dense, spacing_m)
    if len(pos) < 2:
        raise ValueError("the fitted orbit has zero length: nothing to complete")
    pos[0] = p0
    seg = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    tangent = np.gradient(pos, arc, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    return Completion(positions=pos, t=t_now + arc / speed_mps, velocities=tangent * speed_mps,
                      fit=fit, revolutions=float(revolutions), speed_mps=float(speed_mps),
                      spacing_m=float(spacing_m))


def complete_motion(
    t: np.ndarray,
    positions: np.ndarray,
    shape: Shape | str,
    *,
    revolutions: float = 1.0,
    current_position: np.ndarray | None = None,
    speed_mps: float | None = None,
    spacing_m: float = 0.1,
    method: str = "lm",
    loss: str = "soft_l1",
    cone_model: str = DEFAULT_CONE_MODEL,
    fit_options: Mapping[str, Any] | None = None,
    orbit_from: int | None = None,
    segment: SegmentConfig | None = None,
) -> Completion:
    """Fit the partial motion (``t`` (n,) s, ``positions`` (n, 3) m) to ``shape`` and complete it.

    ``current_position`` defaults to the last sample; ``speed_mps`` to the pilot's speed over
    the last second (or the fitted orbit speed if the pilot is hovering). ``fit_options`` are
    further keyword arguments of :func:`~autocomplete3d.geometry.fit.fit_helix`.
    ``orbit_from``: the sample the fit begins at; by default where the orbit begins
    (:func:`orbit_start`, with ``segment``'s settings), 0 to fit every sample.
    """
    if orbit_from is None:
        orbit_from = orbit_start(t, positions, segment)
    elif isinstance(orbit_from, bool) or not isinstance(orbit_from, (int, np.integer)) or not (
            orbit_from == 0 or 0 < orbit_from <= len(np.asarray(t)) - MIN_POINTS):
        raise ValueError(f"orbit_from must be an integer sample index leaving at least "
                         f"{MIN_POINTS} samples; got {orbit_from!r}")
    orbit_from = int(orbit_from)
    fit = fit_helix(np.asarray(t)[orbit_from:], np.asarray(positions)[orbit_from:], shape,
                    method=method, loss=loss, cone_model=cone_model,
                    **dict(fit_options or {}))  # validates the motion (check_motion)
    t, x = np.array(t, dtype=float), np.array(positions, dtype=float)
    if speed_mps is None:
        speed_mps = current_speed(t, x)
        if speed_mps < MIN_SPEED_MPS:
            ds = 1e-3
            pts = fit.params.points(np.array([0.0, ds]))
            speed_mps = float(np.linalg.norm(pts[1] - pts[0]) / ds * fit.params.angular_rate_radps)
    p0 = x[-1] if current_position is None else current_position
    c = completion_from_fit(fit, p0, float(speed_mps), float(t[-1]), revolutions=revolutions,
                            spacing_m=spacing_m)
    return replace(c, orbit_from=orbit_from)


#: The part of a partial motion before the orbit's start is fitted as well if it swept this
#: far round the orbit's centre, or is an orbit of this much turn round a centre of its own
#: (rad; segment.OrbitEstimate.turned_round_rad): a pilot weaving in and out of the orbit,
#: not a flight to it (a transit, even a curved one, turns less).
MAX_APPROACH_TURN_RAD = math.radians(120.0)


def orbit_start(t, positions, segment: SegmentConfig | None = None) -> int:
    """Where the orbit of a partial motion (``t`` (n,) s, ``positions`` (n, 3) m) begins: the
    sample :func:`~autocomplete3d.segment.orbit_span_from_positions` finds once the pilot is
    orbiting, unless what comes before it turned round the orbit's centre or a centre of
    its own by :data:`MAX_APPROACH_TURN_RAD` (losing part of the orbit costs a fit more
    than a little approach does) or too few samples would be left; 0 otherwise (and for input the fit
    refuses, so that it names the problem)."""
    try:
        est = orbit_span_from_positions(t, positions, segment)
    except ValueError:
        return 0
    n = len(np.asarray(t))
    if not est.orbiting or est.start is None or n - est.start < MIN_POINTS:
        return 0
    x = np.asarray(positions, dtype=float)[:est.start + 1]
    if _swept_before(x[:, :2], est) > MAX_APPROACH_TURN_RAD:
        return 0  # it circled the orbit's centre
    before = orbit_span_from_positions(np.asarray(t)[:est.start + 1], x, segment)
    if before.turned_round_rad >= MAX_APPROACH_TURN_RAD:
        return 0  # it circled a centre of its own
    return int(est.start)


def _swept_before(xy: np.ndarray, est) -> float:
    """How far (rad) the path ``xy`` (k, 2) ending at the orbit's start swept round its centre
    in its sense, back from the start at most (points nearer the centre than half the radius,
    where the angle means little, are left out)."""
    rel = xy - est.centre_m
    d = np.hypot(rel[:, 0], rel[:, 1])
    keep = np.isfinite(d) & (d >= 0.5 * est.radius_m)
    if np.count_nonzero(keep) < 2:
        return 0.0
    ang = np.arctan2(rel[keep, 1], rel[keep, 0])
    step = (np.diff(ang) + math.pi) % (2.0 * math.pi) - math.pi
    back = est.direction * np.cumsum(step[::-1])  # swept from each point to the start
    return float(max(back.max(), 0.0))


def completion_error(completion: np.ndarray, intended: np.ndarray, radius_m: float) -> float:
    """Symmetric mean nearest distance between two paths (m, 3) and (k, 3), over ``radius_m``.

    The mean over completion points of the distance to the nearest intended point and vice
    versa, averaged, divided by the orbit radius. Both paths should be densely sampled.
    """
    a = np.asarray(completion, dtype=float)
    b = np.asarray(intended, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or b.ndim != 2 or b.shape[1] != 3 or len(a) == 0 or len(b) == 0:
        raise ValueError("completion and intended must be non-empty (n, 3) arrays")
    if not radius_m > 0:
        raise ValueError(f"radius_m must be > 0, got {radius_m!r}")
    from scipy.spatial import cKDTree

    d_ab = cKDTree(b).query(a)[0]
    d_ba = cKDTree(a).query(b)[0]
    return float(0.5 * (d_ab.mean() + d_ba.mean()) / radius_m)
