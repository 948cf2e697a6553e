"""Streaming change-point detectors on joystick velocity commands.

Input: velocity samples ``(t, v)``, ``t`` in s (strictly increasing), ``v`` (3,) world ENU
m/s. Output: a :class:`ChangePoint` when the motion direction has changed, else ``None``.
The thesis (§4.1) attempts a prediction after the 2nd change point.

Two detectors share one streaming interface (the constructor stores settings, ``reset()``
holds all running state, ``step(t, v)`` is one call per sample):

* :class:`DotProductDetector` -- Algorithm 1 of the thesis (§3.1.1);
* :class:`TurnAngleDetector` -- an improved detector counting quarter turns of the
  smoothed horizontal heading (see its docstring for why).

A bad sample (wrong shape, NaN/inf, speed above ``max_speed_mps``, non-increasing or
non-finite time) never raises: it is dropped, counted in ``dropped`` and leaves the state
unchanged. Sample indices count every sample given to ``step``, dropped ones included, so
they index the caller's stream. :func:`detect` is the offline form: ``reset()`` then a loop
over ``step()``, so offline and streaming results cannot disagree. :func:`detect_turns` is
the turn-angle detector in array form (vector filters, a loop only per change point), with
:func:`accepted_mask` selecting the samples streaming would keep: the same change points,
tested against the loop, for logs processed in bulk (``autocomplete3d predict``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

#: Default bound on a plausible velocity command; faster samples are a unit or parse error.
MAX_SPEED_MPS = 100.0


@dataclass(frozen=True, eq=False)
class ChangePoint:
    """A detected change of motion direction.

    Attributes
    ----------
    index : int
        Index of the sample in the stream (every sample given to ``step`` counts).
    t : float
        Time of that sample, s.
    velocity : np.ndarray
        (3,) m/s, the sample that fired (for Algorithm 1 the new reference). Read-only copy.
    """

    index: int
    t: float
    velocity: np.ndarray

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)):
            raise ValueError(f"index must be an integer, got {self.index!r}")
        if self.index < 0:
            raise ValueError(f"index must be >= 0, got {self.index}")
        if not math.isfinite(float(self.t)):
            raise ValueError(f"t must be finite, got {self.t!r}")
        vel = np.array(self.velocity, dtype=float)
        if vel.shape != (3,) or not np.all(np.isfinite(vel)):
            raise ValueError(f"velocity must be a finite (3,) vector, got {self.velocity!r}")
        vel.setflags(write=False)
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "t", float(self.t))
        object.__setattr__(self, "velocity", vel)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ChangePoint):
            return NotImplemented
        return (
            self.index == other.index
            and self.t == other.t
            and bool(np.array_equal(self.velocity, other.velocity))
        )

    def __hash__(self) -> int:
        return hash((self.index, self.t, self.velocity.tobytes()))


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(val) or val < 0.0 or (val == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return val


def accept_sample(t, v, last_t: float, max_speed_mps: float) -> tuple[float, np.ndarray] | None:
    """``(t, v (3,))`` as floats if the sample is usable, else ``None``.

    Unusable: ``v`` not three numbers, NaN/inf anywhere, speed above ``max_speed_mps``, or
    ``t`` not after ``last_t``. Plain floats: this runs once per joystick sample, where NumPy's
    per-call overhead on 3-vectors dominates.
    """
    try:
        tf = float(t)
        if isinstance(v, np.ndarray) and v.shape != (3,):
            raise ValueError("not a 3-vector")
        x, y, z = (float(c) for c in v)  # wrong length or non-numeric -> ValueError
    except (TypeError, ValueError):
        return None
    if (
        not math.isfinite(tf)
        or tf <= last_t
        or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z))
        or math.sqrt(x * x + y * y + z * z) > max_speed_mps
    ):
        return None
    return tf, np.array((x, y, z))


class _StreamingDetector:
    """Shared bookkeeping: sample validation, indices, dropped count, change points."""

    max_speed_mps: float

    def reset(self) -> None:
        """Forget all running state (indices restart at 0)."""
        self.n_seen = 0
        self.dropped = 0
        self.change_points: list[ChangePoint] = []
        self._last_t = -math.inf
        self._reset_state()

    def _reset_state(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _accept(self, t, v) -> tuple[int, float, np.ndarray] | None:
        """Count the sample; return ``(index, t, v)`` if usable, else count it as dropped."""
        index = self.n_seen
        self.n_seen += 1
        sample = accept_sample(t, v, self._last_t, self.max_speed_mps)
        if sample is None:
            self.dropped += 1
            return None
        self._last_t = sample[0]
        return index, sample[0], sample[1]

    def step(self, t: float, v) -> ChangePoint | None:
        """Process one sample.

        Parameters
        ----------
        t : float
            Time, s; must increase strictly.
        v : array_like, (3,)
            Velocity command, world m/s.

        Returns
        -------
        ChangePoint or None
        """
        sample = self._accept(t, v)
        if sample is None:
            return None
        return self._update(*sample)

    def _update(self, index: int, t: float, v: np.ndarray) -> ChangePoint | None:
        """The detector's own step on an accepted sample (its index, time s, velocity)."""
        raise NotImplementedError  # pragma: no cover - overridden

    def _fire(self, index: int, t: float, v: np.ndarray) -> ChangePoint:
        cp = ChangePoint(index=index, t=t, velocity=v)
        self.change_points.append(cp)
        return cp


class DotProductDetector(_StreamingDetector):
    """Algorithm 1 of the thesis: sign of the dot product with a reference vector.

    The first usable sample with nonzero speed (and at least ``min_speed_mps``) becomes the
    reference ``V_R``. For every later sample ``V_i``, ``d = V_R . V_i``; each ``d < 0``
    increments a counter ``k``; when ``k > consecutive`` a change point fires at ``V_i``,
    ``V_i`` becomes the reference and ``k = 0``. The thesis text says "multiple consecutive
    vectors", so by default (``reset_on_positive=True``) a non-negative product resets ``k``;
    ``reset_on_positive=False`` is the pseudo-code as printed, where ``k`` is reset only after
    a detection (isolated negative samples then add up).

    Consequences pinned by the tests: at a 90 degree box corner ``d = 0`` so the corner does
    not fire, only the next (opposite) leg does: one change point per two corners; and a
    constant climb ``c`` adds ``c^2`` to every product, delaying or suppressing detection.

    Parameters
    ----------
    consecutive : int
        Fire when more than this many negative products are counted (5 in the thesis).
    reset_on_positive : bool
        Reset the counter on a non-negative product (consecutive meaning; default).
    min_speed_mps : float
        Samples slower than this are ignored (neither counted nor reset); 0 ignores none.
    max_speed_mps : float
        Faster samples are dropped as invalid.
    """

    def __init__(
        self,
        consecutive: int = 5,
        reset_on_positive: bool = True,
        min_speed_mps: float = 0.0,
        max_speed_mps: float = MAX_SPEED_MPS,
    ) -> None:
        if isinstance(consecutive, bool) or not isinstance(consecutive, (int, np.integer)):
            raise ValueError(f"consecutive must be an integer, got {consecutive!r}")
        if consecutive < 0:
            raise ValueError(f"consecutive must be >= 0, got {consecutive}")
        self.consecutive = int(consecutive)
        self.reset_on_positive = bool(reset_on_positive)
        self.min_speed_mps = _check_positive("min_speed_mps", min_speed_mps, allow_zero=True)
        self.max_speed_mps = _check_positive("max_speed_mps", max_speed_mps)
        self.reset()

    def _reset_state(self) -> None:
        self.reference: np.ndarray | None = None
        self.k = 0

    def _update(self, index: int, tf: float, vec: np.ndarray) -> ChangePoint | None:
        speed = float(np.linalg.norm(vec))
        if speed < self.min_speed_mps:
            return None
        if self.reference is None:
            if speed > 0.0:
                self.reference = vec
            return None
        d = float(np.dot(self.reference, vec))
        if d < 0.0:
            self.k += 1
            if self.k > self.consecutive:
                self.reference = vec
                self.k = 0
                return self._fire(index, tf, vec)
        elif self.reset_on_positive:
            self.k = 0
        return None


class TurnAngleDetector(_StreamingDetector):
    """Improved detector: one change point per quarter turn of the smoothed heading.

    Why: Algorithm 1 measures the angle to a reference *including* the climb component and
    needs it to exceed 90 degrees, so a box fires at every second corner only, a climbing
    helix late or never, and a burst of stick noise fires at once. A helix's velocity varies
    only perpendicular to its axis, so this detector works in the plane perpendicular to
    ``axis`` (vertical by default: the climb is removed whatever its size) and counts the
    signed turning of the heading there:

    1. spikes are rejected by a running component-wise median of ``median_samples`` samples;
    2. stick jitter by an exponential moving average with time constant ``smoothing_s``
       (using the real time steps, so it does not depend on the sample rate);
    3. samples whose smoothed perpendicular speed is below ``min_speed_mps`` (stick
       released) or below ``min_speed_fraction`` of the typical speed (a slow EMA with time
       constant ``typical_speed_s``) do not update the heading: the heading of a nearly
       cancelled vector, as in a noise reversal, is meaningless. The turn across a pause is
       counted on resuming;
    4. the signed angle between consecutive headings is accumulated; a single step larger
       than ``max_step_rad`` (a reversal, whose sense is ambiguous) is not counted;
    5. a change point fires when the turning since the previous change point reaches
       ``angle_rad - tolerance_rad`` in either sense, and at least ``min_interval_s`` has
       passed since the previous change point (or the first heading). ``angle_rad`` is
       then subtracted, keeping the remainder, so the k-th change point fires at
       ``k angle_rad - tolerance_rad`` of total turning. The tolerance is needed because the
       smoothed heading approaches a corner's full 90 degrees only asymptotically.

    The filters settle during ``warmup_s`` after the first usable sample, before any
    heading is taken.

    The accumulated turning telescopes to the net heading change, so noise on a straight
    flight stays bounded by the noise amplitude instead of adding up. With the default
    quarter turn every box corner fires and a circle fires every 90 degrees; the 2nd change
    point then comes after about 180 degrees of orbit whatever the shape and climb.

    Attributes
    ----------
    turned_rad : float
        Signed turning of the heading since the first heading (the first moving sample
        after the warm-up), rad, counter-clockwise about ``axis`` positive.
    turned_since_change_rad : float
        Turning since the previous change point, minus the carried remainder, rad.

    Parameters
    ----------
    angle_rad : float
        Turning per change point (a quarter turn by default).
    tolerance_rad : float
        Fire this much before the full ``angle_rad``.
    smoothing_s : float
        EMA time constant, s; 0 disables smoothing.
    median_samples : int
        Median window length, samples (odd); 1 disables it.
    min_speed_mps : float
        Minimum smoothed speed perpendicular to ``axis`` for the heading to update, m/s.
    min_speed_fraction : float
        Minimum smoothed perpendicular speed as a fraction of the typical speed, in [0, 1).
    typical_speed_s : float
        Time constant of the typical-speed EMA, s.
    min_interval_s : float
        Minimum time between change points, s.
    warmup_s : float
        No heading is taken during this time after the first usable sample, s (the median
        and EMA start from a single noisy sample).
    max_step_rad : float
        Larger single-step heading changes are not counted.
    axis : array_like, (3,)
        Orbit axis in the world frame (normalised internally); vertical by default.
    max_speed_mps : float
        Faster samples are dropped as invalid.
    """

    def __init__(
        self,
        angle_rad: float = math.pi / 2,
        tolerance_rad: float = math.radians(20.0),
        smoothing_s: float = 0.3,
        median_samples: int = 5,
        min_speed_mps: float = 0.15,
        min_speed_fraction: float = 0.5,
        typical_speed_s: float = 3.0,
        min_interval_s: float = 0.5,
        warmup_s: float = 0.5,
        max_step_rad: float = math.radians(135.0),
        axis=(0.0, 0.0, 1.0),
        max_speed_mps: float = MAX_SPEED_MPS,
    ) -> None:
        self.angle_rad = _check_positive("angle_rad", angle_rad)
        self.tolerance_rad = _check_positive("tolerance_rad", tolerance_rad, allow_zero=True)
        if self.tolerance_rad >= self.angle_rad:
            raise ValueError(
                f"tolerance_rad must be < angle_rad = {self.angle_rad}, got {tolerance_rad!r}"
            )
        self.smoothing_s = _check_positive("smoothing_s", smoothing_s, allow_zero=True)
        if (
            isinstance(median_samples, bool)
            or not isinstance(median_samples, (int, np.integer))
            or median_samples < 1
            or median_samples % 2 == 0
        ):
            raise ValueError(
                f"median_samples must be a positive odd integer, got {median_samples!r}"
            )
        self.median_samples = int(median_samples)
        self.min_speed_mps = _check_positive("min_speed_mps", min_speed_mps, allow_zero=True)
        self.min_speed_fraction = _check_positive(
            "min_speed_fraction", min_speed_fraction, allow_zero=True
        )
        if self.min_speed_fraction >= 1.0:
            raise ValueError(f"min_speed_fraction must be < 1, got {min_speed_fraction!r}")
        self.typical_speed_s = _check_positive("typical_speed_s", typical_speed_s)
        self.min_interval_s = _check_positive("min_interval_s", min_interval_s, allow_zero=True)
        self.warmup_s = _check_positive("warmup_s", warmup_s, allow_zero=True)
        self.max_step_rad = _check_positive("max_step_rad", max_step_rad)
        if self.max_step_rad > math.pi:
            raise ValueError(f"max_step_rad must be <= pi, got {max_step_rad!r}")
        ax = np.asarray(axis, dtype=float)
        if ax.shape != (3,) or not np.all(np.isfinite(ax)) or np.linalg.norm(ax) == 0.0:
            raise ValueError(f"axis must be a finite nonzero (3,) vector, got {axis!r}")
        self.axis = ax / np.linalg.norm(ax)
        self.max_speed_mps = _check_positive("max_speed_mps", max_speed_mps)
        self.reset()

    def _reset_state(self) -> None:
        # Plain floats: this runs once per joystick sample (and over every sample of a
        # dataset when training), where NumPy's per-call overhead on 3-vectors dominates.
        self._window: deque[tuple[float, float, float]] = deque(maxlen=self.median_samples)
        self._smoothed: tuple[float, float, float] | None = None
        self._smoothed_t = -math.inf
        self._t_first = math.nan
        self._typical_speed = 0.0
        self._heading: tuple[float, float, float] | None = None  # last perpendicular direction
        self._t_last_change = math.nan
        self.turned_rad = 0.0
        self.turned_since_change_rad = 0.0
        self._axis3 = tuple(float(a) for a in self.axis)

    def _perpendicular(self, v) -> tuple[float, float, float]:
        ax, ay, az = self._axis3
        d = v[0] * ax + v[1] * ay + v[2] * az
        return (v[0] - d * ax, v[1] - d * ay, v[2] - d * az)

    def _median(self) -> tuple[float, float, float]:
        w = self._window
        if len(w) == 1:
            return w[0]
        k = len(w) // 2
        if len(w) % 2:
            return tuple(sorted(c)[k] for c in zip(*w, strict=True))  # type: ignore[return-value]
        return tuple(0.5 * (sorted(c)[k - 1] + sorted(c)[k]) for c in zip(*w, strict=True))  # type: ignore[return-value]

    def _update(self, index: int, tf: float, vec: np.ndarray) -> ChangePoint | None:
        self._window.append((float(vec[0]), float(vec[1]), float(vec[2])))
        filtered = self._median()
        raw_speed = math.hypot(*self._perpendicular(filtered))
        if self._smoothed is None:
            self._smoothed = filtered
            self._typical_speed = raw_speed
            self._t_first = tf
        else:
            dt = tf - self._smoothed_t
            if self.smoothing_s == 0.0:
                self._smoothed = filtered
            else:
                alpha = 1.0 - math.exp(-dt / self.smoothing_s)
                sm = self._smoothed
                self._smoothed = (
                    sm[0] + alpha * (filtered[0] - sm[0]),
                    sm[1] + alpha * (filtered[1] - sm[1]),
                    sm[2] + alpha * (filtered[2] - sm[2]),
                )
            beta = 1.0 - math.exp(-dt / self.typical_speed_s)
            self._typical_speed += beta * (raw_speed - self._typical_speed)
        self._smoothed_t = tf

        if tf - self._t_first < self.warmup_s:
            return None  # the filters have not settled: the first headings are noise
        px, py, pz = self._perpendicular(self._smoothed)
        speed = math.hypot(px, py, pz)
        floor = max(self.min_speed_mps, self.min_speed_fraction * self._typical_speed)
        if speed < floor or speed == 0.0:
            return None
        heading = (px / speed, py / speed, pz / speed)
        if self._heading is None:
            self._heading = heading
            self._t_last_change = tf
            return None
        hx, hy, hz = self._heading
        cx, cy, cz = (hy * heading[2] - hz * heading[1], hz * heading[0] - hx * heading[2],
                      hx * heading[1] - hy * heading[0])
        ax, ay, az = self._axis3
        dtheta = math.atan2(
            ax * cx + ay * cy + az * cz,
            hx * heading[0] + hy * heading[1] + hz * heading[2],
        )
        self._heading = heading
        if abs(dtheta) > self.max_step_rad:
            return None
        self.turned_rad += dtheta
        self.turned_since_change_rad += dtheta
        threshold = self.angle_rad - self.tolerance_rad
        if (
            abs(self.turned_since_change_rad) >= threshold
            and tf - self._t_last_change >= self.min_interval_s
        ):
            self.turned_since_change_rad -= math.copysign(
                self.angle_rad, self.turned_since_change_rad
            )
            self._t_last_change = tf
            return self._fire(index, tf, vec)
        return None


def accepted_mask(t, v, max_speed_mps: float = MAX_SPEED_MPS) -> np.ndarray:
    """Which samples of ``t (n,)``, ``v (n, 3)`` :func:`accept_sample` would keep, as a stream.

    A sample is kept if its time and velocity are finite, its speed at most
    ``max_speed_mps``, and its time after every earlier kept sample's (a dropped sample does
    not move the clock, so only usable samples count in that running maximum).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float)
    if v.shape != (len(t), 3):
        raise ValueError(f"v must be (n, 3) with n = len(t) = {len(t)}; got {v.shape}")
    with np.errstate(invalid="ignore", over="ignore"):
        usable = np.isfinite(t) & np.all(np.isfinite(v), axis=1)
        usable &= np.sqrt(np.einsum("ij,ij->i", v, v)) <= max_speed_mps
    clock = np.maximum.accumulate(np.where(usable, t, -np.inf))
    before = np.concatenate(([-np.inf], clock[:-1]))
    return usable & (t > before)


def _ema_scan(x: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """``y_0 = x_0``, ``y_i = keep_i y_{i-1} + (1 - keep_i) x_i`` along axis 0.

    A Hillis-Steele scan of the affine maps ``y -> keep y + (1 - keep) x``: log2(n) vector
    steps with products of factors in [0, 1] (no division, so no overflow on long gaps).
    Equal to the sequential loop up to rounding (~1e-15 relative). ``keep`` is ``(n,)`` or
    of ``x``'s shape (one factor per column: several filters in one scan, each column's
    numbers those of its own scan).
    """
    a = np.array(keep, dtype=float)
    if a.shape != x.shape:
        a = a.reshape(len(x), *([1] * (x.ndim - 1)))
    b = (1.0 - a) * x
    a[0] = 0.0
    b[0] = x[0]
    step = 1
    while step < len(x):
        b[step:] += a[step:] * b[:-step]
        a[step:] *= a[:-step]  # overlapping operands: NumPy reads a copy
        step *= 2
    return b


def _running_median(v: np.ndarray, width: int) -> np.ndarray:
    """Component-wise median of the last ``width`` samples (fewer at the start), as the
    streaming window: the middle of the sorted values, the mean of the two middle ones for
    an even count. Width 5 (the default) by a min/max network over shifted views, which
    selects the same value as sorting each window, several times faster."""
    n = len(v)
    out = np.empty_like(v)
    head = min(width - 1, n)
    for i in range(head):
        w = np.sort(v[: i + 1], axis=0)
        k = (i + 1) // 2
        out[i] = w[k] if (i + 1) % 2 else 0.5 * (w[k - 1] + w[k])
    if n > head and width == 5:
        a, b, c, d, e = (v[j:n - 4 + j] for j in range(5))
        f = np.maximum(np.minimum(a, b), np.minimum(c, d))  # 2nd smallest of a..d or less
        g = np.minimum(np.maximum(a, b), np.maximum(c, d))  # 2nd largest of a..d or more
        lo, hi = np.minimum(f, g), np.maximum(f, g)
        out[head:] = np.maximum(lo, np.minimum(hi, e))  # the median of e, f, g
    elif n > head:
        windows = np.lib.stride_tricks.sliding_window_view(v, width, axis=0)  # (m, 3, width)
        out[head:] = np.sort(windows, axis=2)[:, :, width // 2]
    return out


def detect_turns(detector: TurnAngleDetector, t, v) -> list[ChangePoint]:
    """Array form of :class:`TurnAngleDetector` over usable samples ``t (n,)``, ``v (n, 3)``.

    The same change points as streaming the samples through ``detector.step`` (tested on
    simulated flights), at a small fraction of the cost: the filters are vector operations
    and only the firing rule, which carries state from one change point to the next, is
    searched change point by change point (:func:`_fire_positions`). Indices are positions
    in ``t``. The samples must be usable (see :func:`accepted_mask`); ``detector``'s running
    state is not touched.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float)
    return [ChangePoint(index=k, t=float(t[k]), velocity=v[k]) for k in turn_positions(detector, t, v)]


def turn_positions(detector: TurnAngleDetector, t, v) -> list[int]:
    """The positions in ``t`` of the change points :func:`detect_turns` finds, without
    making them (what :func:`recognise.recognise_many` needs)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    return track_positions(detector, t, turn_track(detector, t, v))


def track_positions(detector: TurnAngleDetector, t, track: TurnTrack) -> list[int]:
    """The change points' positions in ``t`` (n,) s given the detector's ``track`` of them."""
    d = detector
    if track.first < 0:
        return []
    t = np.asarray(t, dtype=float).reshape(-1)
    return _fire_positions(track.pos, track.turned, t[track.pos], d.angle_rad - d.tolerance_rad,
                           d.angle_rad, d.min_interval_s, float(t[track.first]))


@dataclass(frozen=True, eq=False)
class TurnTrack:
    """How the heading turned over a log, as :class:`TurnAngleDetector` counts it.

    Attributes
    ----------
    first : int
        Position of the first sample with a heading (the reference of the first turn), -1 if
        fewer than two samples have one.
    pos : np.ndarray
        ``(m,)`` int positions of the samples whose turn counts.
    turned : np.ndarray
        ``(m,)`` rad, the turn so far after each of them, signed (counter-clockwise about
        the detector's axis positive): the values :attr:`TurnAngleDetector.turned_rad` takes
        when the samples are streamed, up to rounding (~1e-15 rad; tested).
    """

    first: int
    pos: np.ndarray
    turned: np.ndarray


def turn_track(detector: TurnAngleDetector, t, v) -> TurnTrack:
    """The array form of :class:`TurnAngleDetector`'s heading and turn over usable samples
    ``t (n,)``, ``v (n, 3)`` (see :func:`detect_turns`); ``detector``'s state is not touched."""
    d = detector
    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float)
    n = len(t)
    if v.shape != (n, 3):
        raise ValueError(f"v must be (n, 3) with n = len(t) = {n}; got {v.shape}")
    none = TurnTrack(first=-1, pos=np.empty(0, dtype=np.int64), turned=np.empty(0))
    if n == 0:
        return none
    axis = d.axis

    def perpendicular(x: np.ndarray) -> np.ndarray:
        return x - (x @ axis)[:, None] * axis[None, :]

    filtered = _running_median(v, d.median_samples)
    raw_speed = np.linalg.norm(perpendicular(filtered), axis=1)
    dt = np.diff(t, prepend=t[0])
    if d.smoothing_s == 0.0:
        smoothed = filtered
        typical = _ema_scan(raw_speed, np.exp(-dt / d.typical_speed_s))
    else:  # both filters in one scan: columns vx, vy, vz, then the raw speed
        keep = np.empty((n, 4))
        keep[:, :3] = np.exp(-dt / d.smoothing_s)[:, None]
        keep[:, 3] = np.exp(-dt / d.typical_speed_s)
        both = _ema_scan(np.column_stack([filtered, raw_speed]), keep)
        smoothed, typical = both[:, :3], both[:, 3]
    p = perpendicular(smoothed)
    speed = np.linalg.norm(p, axis=1)
    floor = np.maximum(d.min_speed_mps, d.min_speed_fraction * typical)
    moving = (t - t[0] >= d.warmup_s) & (speed >= floor) & (speed != 0.0)
    at = np.flatnonzero(moving)
    if len(at) < 2:
        return none
    heading = p[at] / speed[at, None]
    prev, cur = heading[:-1], heading[1:]
    cross = np.empty_like(prev)  # np.cross's products, without its generality
    cross[:, 0] = prev[:, 1] * cur[:, 2] - prev[:, 2] * cur[:, 1]
    cross[:, 1] = prev[:, 2] * cur[:, 0] - prev[:, 0] * cur[:, 2]
    cross[:, 2] = prev[:, 0] * cur[:, 1] - prev[:, 1] * cur[:, 0]
    dtheta = np.arctan2(cross @ axis, np.einsum("ij,ij->i", prev, cur))
    counted = np.abs(dtheta) <= d.max_step_rad
    pos = at[1:][counted]  # samples whose turn counts, and where the rule is checked
    return TurnTrack(first=int(at[0]), pos=pos, turned=np.cumsum(dtheta[counted]))


def _fire_positions(pos, turned, t, threshold: float, angle: float, min_interval: float,
                    t_start: float, window: int = 256) -> list[int]:
    """The firing rule of :meth:`TurnAngleDetector.step` over ``turned (m,)``, the turn so
    far at each counted sample, rad, at times ``t (m,)``: a change point wherever the turn
    since the last one reaches ``threshold`` at least ``min_interval`` after it, which then
    moves the reference by ``angle``; returns the ``pos (m,)`` of those samples.

    The rule carries state from one change point to the next, so each next one is searched
    for in vector steps over windows of ``window`` samples (the same float operations as the
    sample loop, so the same change points).
    """
    out: list[int] = []
    offset, t_last = 0.0, t_start
    j, m = 0, len(turned)
    while j < m:
        since = turned[j:j + window] - offset  # the turn since the last change point
        hits = np.flatnonzero((np.abs(since) >= threshold) & (t[j:j + window] - t_last >= min_interval))
        if not len(hits):
            j += window
            continue
        i = j + int(hits[0])
        offset += math.copysign(angle, float(since[hits[0]]))
        t_last = float(t[i])
        out.append(int(pos[i]))
        j = i + 1
    return out


def detect(detector: DotProductDetector | TurnAngleDetector, t, v) -> list[ChangePoint]:
    """Offline detection: ``detector.reset()`` then ``step`` over every sample.

    Parameters
    ----------
    detector : DotProductDetector or TurnAngleDetector
        Its settings are used; its running state is reset first.
    t : array_like, (n,)
        Times, s.
    v : array_like, (n, 3)
        Velocity commands, world m/s.

    Returns
    -------
    list of ChangePoint
        Identical to streaming the same samples through ``step``.
    """
    t_arr = np.asarray(t, dtype=float)
    v_arr = np.asarray(v, dtype=float)
    if t_arr.ndim != 1:
        raise ValueError(f"t must be 1-D (n,), got shape {t_arr.shape}")
    if v_arr.ndim != 2 or v_arr.shape[1] != 3:
        raise ValueError(f"v must be (n, 3), got shape {v_arr.shape}")
    if v_arr.shape[0] != t_arr.shape[0]:
        raise ValueError(f"t has {t_arr.shape[0]} samples but v has {v_arr.shape[0]}")
    detector.reset()
    for ti, vi in zip(t_arr, v_arr, strict=True):
        detector.step(ti, vi)
    return list(detector.change_points)


#: Detector classes by name: the thesis's Algorithm 1 and the improved turn-angle detector.
DETECTORS: dict[str, type] = {"thesis": DotProductDetector, "turn": TurnAngleDetector}
