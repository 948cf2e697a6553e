"""Classifier inputs: resampling, pilot-invariant normalisation and train-time augmentation.

Input: variable-length velocity commands ``(m, 3)`` (world ENU, m/s, equally spaced in time).
Output: the network input ``(b, n, c)`` float32, ``n = 200`` by default.

What varies between pilots and places and must not change the class:

* **sample rate and duration** -- :func:`autocomplete3d.resample.interpolate` over normalised
  time (after a box anti-alias filter when the motion is much longer than ``n``), or the
  thesis's Algorithm 2 (:func:`autocomplete3d.resample.resample`, PAA down / zero pad up);
* **speed and shape size** -- velocities are divided by the mean speed;
* **heading** -- rotation about z so that the initial horizontal heading is +x;
* **turning direction** -- a mirror (y -> -y) so that the net turning is counter-clockwise.

The climb (vz) keeps its sign: climbing round a cone is a cue. Axis tilt is not normalised
(the vertical is known); robustness to small tilts comes from augmentation.

Channels: ``"velocity"`` is the thesis's three (vx, vy, vz), ``"kinematic"`` adds the
horizontal speed and the turning rate, two quantities that separate the shapes directly
(a box turns in bursts, a cone's horizontal speed or turning rate drifts); ``"geometric"``
adds the relative curvature, ``"axis"`` the distance from a fitted axis and the height
(:mod:`.axis`).

Everything here is pure NumPy so that inference needs no torch import.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from autocomplete3d.classify.axis import axis_channels
from autocomplete3d.geometry.frames import rot_z
from autocomplete3d.resample import DEFAULT_LENGTH, interpolation_weights, resample

RESAMPLINGS: tuple[str, ...] = ("interpolate", "paa")
CHANNELS: dict[str, int] = {"velocity": 3, "kinematic": 5, "geometric": 6, "axis": 8}

#: Samples of the resampled motion averaged to find the initial heading.
_HEADING_SAMPLES = 5
#: Width of the moving average of the turning-rate channel, samples of 200.
_TURN_SMOOTHING = 9


@dataclass(frozen=True)
class FeatureConfig:
    """How a motion becomes a network input.

    Parameters
    ----------
    length : int
        Network input length ``n`` (200 in the thesis).
    resampling : {"interpolate", "paa"}
        Linear interpolation over normalised time (anti-aliased), or Algorithm 2 of the thesis.
    normalise : bool
        Divide by the mean speed, rotate the initial heading to +x, mirror to counter-clockwise.
    channels : {"velocity", "kinematic", "geometric", "axis"}
        Three velocity channels (thesis), five (plus horizontal speed and turning rate),
        six (plus the horizontal curvature relative to its mean over the motion: flat for a
        cylinder's orbit, trending as a cone's orbit shrinks or widens, peaked at a box's
        corners; it does not change with the pilot's speed), or eight (plus the distance
        from an axis fitted to the integrated path and the height, both relative to the
        mean distance: :mod:`.axis`).
    smoothing : int
        Width (samples of ``length``) of a centred moving average applied to the resampled
        velocities before any channel is made; 0 = none. A pilot who corrects in discrete,
        overshooting moves weaves round the orbit every second or two: that weave swamps
        the orbit-scale shape (a circle's constant turn, a cone's drift, a box's corners)
        in every velocity-derived channel, and a window of a few percent of the motion
        removes it while keeping the corners.
    """

    length: int = DEFAULT_LENGTH
    resampling: str = "interpolate"
    normalise: bool = True
    channels: str = "kinematic"
    smoothing: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.length, bool) or not isinstance(self.length, (int, np.integer)):
            raise ValueError(f"length must be an integer, got {self.length!r}")
        if self.length < 8:
            raise ValueError(f"length must be >= 8, got {self.length}")
        if self.resampling not in RESAMPLINGS:
            raise ValueError(
                f"resampling must be one of {', '.join(RESAMPLINGS)}, got {self.resampling!r}"
            )
        if self.channels not in CHANNELS:
            raise ValueError(
                f"channels must be one of {', '.join(CHANNELS)}, got {self.channels!r}"
            )
        object.__setattr__(self, "length", int(self.length))
        object.__setattr__(self, "normalise", bool(self.normalise))
        sm = self.smoothing
        if isinstance(sm, bool) or not isinstance(sm, (int, np.integer)) or not (
                0 <= sm <= self.length // 4):
            raise ValueError(f"smoothing must be an integer in [0, length/4], got {sm!r}")
        object.__setattr__(self, "smoothing", int(sm))

    @property
    def n_channels(self) -> int:
        """Number of input channels ``c``."""
        return CHANNELS[self.channels]


@dataclass(frozen=True)
class AugmentConfig:
    """Train-time random perturbations of a raw motion (all seeded through a Generator).

    Parameters
    ----------
    yaw : bool
        Rotate about z by a uniform random angle.
    mirror : bool
        Reflect y -> -y with probability 1/2 (the other turning direction).
    tilt_max_rad : float
        Rotate about a random horizontal axis by up to this angle, rad (axis tilt).
    speed_scale : (float, float)
        Log-uniform range of a global speed factor (speed and shape size).
    time_stretch : (float, float)
        Log-uniform range of a length factor (sample-rate change, by linear resampling).
    speed_wobble : float
        Amplitude of a slow random speed modulation ``1 + a sin(...)``, fraction. Off by
        default: scaling the speed while keeping each sample's turn changes the path's
        curvature (a slower pilot who turns as much per sample flies a tighter circle), which
        is exactly the signal that tells a cone's shrinking orbit from a cylinder's.
    noise : float
        Standard deviation of white noise, as a fraction of the mean speed.
    lead_in : float
        Probability of a straight lead-in: flight at the motion's mean speed along its first
        command turned by up to 90 degrees about z (an approach to the orbit), over up to
        ``lead_in_fraction`` of its samples, put before it. 0 (default) draws nothing.
    lead_in_fraction : float
        Longest lead-in, as a fraction of the motion's samples.
    """

    yaw: bool = True
    mirror: bool = True
    tilt_max_rad: float = 0.3
    speed_scale: tuple[float, float] = (0.5, 2.0)
    time_stretch: tuple[float, float] = (0.5, 2.0)
    speed_wobble: float = 0.0
    noise: float = 0.05
    lead_in: float = 0.0
    lead_in_fraction: float = 0.15

    def __post_init__(self) -> None:
        if not np.isfinite(self.tilt_max_rad) or not 0.0 <= self.tilt_max_rad <= np.pi / 2:
            raise ValueError(f"tilt_max_rad must be in [0, pi/2], got {self.tilt_max_rad!r}")
        for name in ("speed_scale", "time_stretch"):
            lo, hi = (float(x) for x in getattr(self, name))
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo <= hi):
                raise ValueError(
                    f"{name} must be a range 0 < lo <= hi, got {getattr(self, name)!r}"
                )
            object.__setattr__(self, name, (lo, hi))
        if not np.isfinite(self.speed_wobble) or not 0.0 <= self.speed_wobble < 1.0:
            raise ValueError(f"speed_wobble must be in [0, 1), got {self.speed_wobble!r}")
        if not np.isfinite(self.noise) or self.noise < 0.0:
            raise ValueError(f"noise must be >= 0, got {self.noise!r}")
        for name in ("lead_in", "lead_in_fraction"):
            value = getattr(self, name)
            if not np.isfinite(value) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")


def check_motion(v, name: str = "motion") -> np.ndarray:
    """Return ``v`` as a float ``(m, 3)`` array, ``m >= 1``; raise ``ValueError`` otherwise."""
    arr = np.asarray(v, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must be a (m, 3) velocity array, got shape {arr.shape}")
    if arr.shape[0] < 1:
        raise ValueError(f"{name} is empty: a motion needs at least one sample")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def as_motion_list(X) -> list[np.ndarray] | Prefixes:
    """Accept one motion ``(m, 3)``, a batch ``(b, m, 3)`` or a sequence of ``(m_i, 3)``
    (:class:`Prefixes` are returned as they are: their motions were checked once)."""
    if isinstance(X, Prefixes):
        if len(X) == 0:
            raise ValueError("X is empty: give at least one motion")
        return X
    if isinstance(X, np.ndarray):
        if X.ndim == 2:
            return [check_motion(X)]
        if X.ndim == 3:
            return [check_motion(x, f"motion {i}") for i, x in enumerate(X)]
        raise ValueError(f"X must be (m, 3), (b, m, 3) or a list of (m, 3), got shape {X.shape}")
    if isinstance(X, (str, bytes)) or not isinstance(X, Sequence):
        raise ValueError(
            f"X must be an array or a sequence of (m, 3) arrays, got {type(X).__name__}"
        )
    if len(X) == 0:
        raise ValueError("X is empty: give at least one motion")
    return [check_motion(x, f"motion {i}") for i, x in enumerate(X)]


@dataclass(frozen=True, eq=False)
class Motions:
    """Whole motions whose leading parts are classified again and again (each decision of
    a streamed log classifies the samples seen so far): checked, concatenated and summed
    once, so that a batch of leading parts (:meth:`prefixes`) is neither copied nor
    summed again. Build with :meth:`of`.

    Attributes
    ----------
    flat : np.ndarray
        ``(sum m_i, 3)`` the motions one after another; motion ``i`` from row ``start[i]``.
    start : np.ndarray
        ``(k,)`` int.
    length : np.ndarray
        ``(k,)`` int, ``m_i``.
    sums : np.ndarray
        ``(sum (m_i + 1), 3)`` running sums of each motion after a zero row, motion ``i``
        from row ``sums_start[i]``: those of a leading part are the first ones of its
        motion's (a running sum adds in order), which the anti-alias filter uses.
    sums_start : np.ndarray
        ``(k,)`` int.
    """

    flat: np.ndarray
    start: np.ndarray
    length: np.ndarray
    sums: np.ndarray
    sums_start: np.ndarray

    @classmethod
    def of(cls, motions: Sequence) -> Motions:
        """Motions ``(m_i, 3)``, finite (``m_i = 0`` allowed: it has no leading parts)."""
        arrs = []
        for i, v in enumerate(motions):
            arr = np.asarray(v, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3:
                raise ValueError(f"motion {i} must be a (m, 3) velocity array, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"motion {i} contains NaN or infinite values")
            arrs.append(arr)
        length = np.array([len(a) for a in arrs], dtype=np.int64)
        zero = np.zeros((1, 3))
        flat = np.concatenate([zero[:0], *arrs])
        sums = np.concatenate([zero[:0], *(np.cumsum(np.vstack([zero, a]), axis=0) for a in arrs)])
        return cls(
            flat=flat, start=_starts(length), length=length, sums=sums,
            sums_start=_starts(length + 1),
        )  # fmt: skip

    def prefixes(self, which, lengths) -> Prefixes:
        """The first ``lengths[j]`` samples of motion ``which[j]``, for every ``j``."""
        which = np.asarray(which, dtype=np.int64).reshape(-1)
        lengths = np.asarray(lengths, dtype=np.int64).reshape(-1)
        if len(which) != len(lengths):
            raise ValueError(f"which and lengths differ in length: {len(which)} != {len(lengths)}")
        if len(which) and (which.min() < 0 or which.max() >= len(self.length)):
            raise ValueError(f"which must index the {len(self.length)} motions; got {which}")
        if np.any(lengths < 1) or np.any(lengths > self.length[which]):
            raise ValueError("every prefix needs 1 to m_i samples of its motion")
        return Prefixes(source=self, which=which, lengths=lengths)


@dataclass(frozen=True, eq=False)
class Prefixes(Sequence):
    """Leading parts of :class:`Motions`, a sequence of ``(m_j, 3)`` arrays: item ``j`` is
    the first ``lengths[j]`` samples of motion ``which[j]``.

    Anything that classifies a sequence of motions takes it; :func:`features` gives the
    same numbers as for the list of those arrays, from the source's concatenation and
    running sums."""

    source: Motions
    which: np.ndarray
    lengths: np.ndarray

    def __len__(self) -> int:
        return len(self.which)

    def __getitem__(self, j):
        if isinstance(j, slice):
            return [self[i] for i in range(len(self))[j]]
        a = self.source.start[self.which[j]]
        return self.source.flat[a:a + self.lengths[j]]


def _starts(length: np.ndarray) -> np.ndarray:
    """Where each of consecutive blocks of ``length`` rows starts."""
    return np.concatenate(([0], np.cumsum(length)[:-1])).astype(np.int64)


def _rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation matrix about a unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def stretch_time(v: np.ndarray, factor: float) -> np.ndarray:
    """Linearly resample ``(m, 3)`` to ``max(2, round(m * factor))`` samples (sample-rate change)."""
    m = v.shape[0]
    if m < 2:
        return v.copy()
    m_new = max(2, int(round(m * factor)))
    s_in = np.linspace(0.0, 1.0, m)
    s_out = np.linspace(0.0, 1.0, m_new)
    return np.stack([np.interp(s_out, s_in, v[:, k]) for k in range(3)], axis=1)


def augment(v, rng: np.random.Generator, config: AugmentConfig | None = None) -> np.ndarray:
    """One random perturbation of a raw motion (rotation, scale, stretch, wobble, noise).

    Parameters
    ----------
    v : array_like, (m, 3)
        Velocity commands, m/s.
    rng : numpy.random.Generator
        Source of randomness (seeded by the caller).
    config : AugmentConfig, optional
        Ranges; the defaults when omitted.

    Returns
    -------
    np.ndarray
        ``(m', 3)``, a new array; ``m'`` differs from ``m`` when time is stretched.
    """
    cfg = config or AugmentConfig()
    x = check_motion(v)
    if cfg.lead_in > 0.0 and rng.random() < cfg.lead_in:
        k = int(rng.uniform(0.0, cfg.lead_in_fraction) * len(x))
        first = x[0] / max(float(np.linalg.norm(x[0])), 1e-9)
        speed = float(np.mean(np.linalg.norm(x, axis=1)))
        heading = rot_z(rng.uniform(-0.5 * np.pi, 0.5 * np.pi)) @ first
        x = np.vstack([np.tile(speed * heading, (k, 1)), x])
    rot = np.eye(3)
    if cfg.yaw:
        rot = rot_z(rng.uniform(0.0, 2.0 * np.pi)) @ rot
    if cfg.mirror and rng.random() < 0.5:
        rot = np.diag([1.0, -1.0, 1.0]) @ rot
    if cfg.tilt_max_rad > 0.0:
        phi = rng.uniform(0.0, 2.0 * np.pi)
        axis = np.array([np.cos(phi), np.sin(phi), 0.0])
        rot = _rot_axis(axis, rng.uniform(0.0, cfg.tilt_max_rad)) @ rot
    lo, hi = cfg.speed_scale
    scale = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    x = (x @ rot.T) * scale
    lo, hi = cfg.time_stretch
    if hi > lo or lo != 1.0:
        x = stretch_time(x, float(np.exp(rng.uniform(np.log(lo), np.log(hi)))))
    m = x.shape[0]
    if cfg.speed_wobble > 0.0:
        s = np.linspace(0.0, 1.0, m)
        cycles = rng.uniform(0.3, 3.0)
        gain = 1.0 + rng.uniform(0.0, cfg.speed_wobble) * np.sin(
            2.0 * np.pi * cycles * s + rng.uniform(0.0, 2.0 * np.pi)
        )
        x = x * gain[:, None]
    if cfg.noise > 0.0:
        sigma = cfg.noise * float(np.mean(np.linalg.norm(x, axis=1)))
        x = x + rng.normal(0.0, sigma, size=x.shape)
    return x


def resample_batch(
    motions: Sequence[np.ndarray] | Prefixes, config: FeatureConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Resample motions ``(m_i, 3)`` to ``(b, n, 3)``; also how many leading samples are real.

    ``"paa"``: Algorithm 2 (PAA down, zero padding up). ``"interpolate"``: linear
    interpolation (:func:`resample.interpolation_weights`); a motion longer than ``2 n`` is
    first smoothed by a centred moving average over about ``m / n`` samples (narrowed
    symmetrically at the ends, so every value stays centred on its own sample), as
    interpolation alone would alias its stick noise. Vectorised over the batch, and each
    row's result does not depend on the others (a batch of one gives the same numbers).
    """
    n = config.length
    b = len(motions)
    if config.resampling == "paa":
        x = np.empty((b, n, 3))
        for i, v in enumerate(motions):
            x[i] = resample(v, n)
        return x, np.array([min(v.shape[0], n) for v in motions], dtype=np.int64)
    prefixes = isinstance(motions, Prefixes)
    if prefixes:  # rows of the source's concatenation
        m, flat = motions.lengths, motions.source.flat
        start = motions.source.start[motions.which][:, None]
    else:
        m = np.array([v.shape[0] for v in motions], dtype=np.int64)
        start, flat = _starts(m)[:, None], np.concatenate(motions)
    lo, hi, frac = interpolation_weights(m, n)
    x = np.empty((b, n, 3))
    long = m > 2 * n
    smooth, plain = np.flatnonzero(long), np.flatnonzero(~long)
    # The weights are (b, n) and multiply each coordinate in turn: NumPy broadcasts a
    # (b, n, 1) operand over a trailing axis of 3 several times slower.
    if len(plain):  # interpolated as they are (the long ones are smoothed below)
        fp, start = frac[plain], start[plain]
        # np.take: rows gathered several times faster than by fancy indexing
        a, c = np.take(flat, start + lo[plain], axis=0), np.take(flat, start + hi[plain], axis=0)
        x[plain] = np.stack([(1.0 - fp) * a[:, :, k] + fp * c[:, :, k] for k in range(3)], axis=2)
    if len(smooth):
        ms = m[smooth][:, None]
        if prefixes:  # a prefix's running sums are the first ones of its motion's
            sums = motions.source.sums
            c0 = motions.source.sums_start[motions.which[smooth]][:, None]
        else:
            rows = [motions[i] for i in smooth]
            sums = np.concatenate(
                [np.cumsum(np.vstack([np.zeros((1, 3)), v]), axis=0) for v in rows]
            )
            c0 = _starts(ms[:, 0] + 1)[:, None]

        def window(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Sums (b, n, 3) and lengths (b, n) of the averaging windows centred on ``idx``."""
            half = np.minimum(np.minimum((ms // n) // 2, idx), ms - 1 - idx)
            ends = np.take(sums, c0 + idx + half + 1, axis=0)
            return ends - np.take(sums, c0 + idx - half, axis=0), 2 * half + 1

        f = frac[smooth]
        (a, na), (c, nc) = window(lo[smooth]), window(hi[smooth])
        x[smooth] = np.stack(
            [(1.0 - f) * (a[:, :, k] / na) + f * (c[:, :, k] / nc) for k in range(3)], axis=2
        )
    return x, np.full(b, n, dtype=np.int64)


def resample_motion(v: np.ndarray, config: FeatureConfig) -> tuple[np.ndarray, int]:
    """Resample one motion to ``(n, 3)``; also return how many leading samples are real."""
    x, valid = resample_batch([v], config)
    return x[0], int(valid[0])


def normalise_batch(x: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Speed, heading and turning-direction normalisation of resampled motions.

    Parameters
    ----------
    x : np.ndarray, (b, n, 3)
        Resampled velocities, m/s; samples at or after ``valid[i]`` are padding (zeros).
    valid : np.ndarray, (b,)
        Number of real leading samples of each motion.

    Returns
    -------
    np.ndarray
        ``(b, n, 3)``: divided by the mean speed over the real samples, rotated about z so
        the initial horizontal heading is +x, mirrored so the net turning is
        counter-clockwise. A motion with no speed is returned unchanged.
    """
    b, n, _ = x.shape
    mask = np.arange(n)[None, :] < valid[:, None]
    speed = _norm(x)
    mean_speed = (speed * mask).sum(axis=1) / np.maximum(mask.sum(axis=1), 1)
    scale = np.where(mean_speed > 1e-9, mean_speed, 1.0)
    u = x / scale[:, None, None]
    # Initial heading: the first samples whose horizontal speed is a fair part of the typical
    # one (a pilot may climb or hover before orbiting, where the heading means nothing).
    h = _norm(u[:, :, :2])
    typical = _prefix_median(h, valid)
    moving = mask & (h >= 0.3 * typical[:, None]) & (h > 1e-9)
    rank = np.cumsum(moving, axis=1)
    first = moving & (rank <= _HEADING_SAMPLES)
    head = np.stack([(u[:, :, k] * first).sum(axis=1) for k in range(2)], axis=1)
    angle = np.where(_norm(head) > 1e-12, np.arctan2(head[:, 1], head[:, 0]), 0.0)
    c, s = np.cos(-angle)[:, None], np.sin(-angle)[:, None]
    out = np.empty_like(u)
    out[:, :, 0] = c * u[:, :, 0] - s * u[:, :, 1]
    out[:, :, 1] = s * u[:, :, 0] + c * u[:, :, 1]
    out[:, :, 2] = u[:, :, 2]
    turning = _turn(out).sum(axis=1)
    out[:, :, 1] *= np.where(turning < 0.0, -1.0, 1.0)[:, None]
    return out


def _norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, of 2 or 3 components: the numbers of
    ``np.linalg.norm(a, axis=-1)`` (the squares added left to right, as NumPy reduces an
    axis that short), several times faster (NumPy's reduction of such an axis is slow)."""
    if a.shape[-1] not in (2, 3):
        raise ValueError(f"expected 2 or 3 components, got {a.shape[-1]}")
    s = a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1]
    if a.shape[-1] == 3:
        s += a[..., 2] * a[..., 2]
    return np.sqrt(s)


def _prefix_median(a: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Median of each row's first ``valid[i]`` entries, 0 for an empty row: ``(b,)``.

    The same values as ``np.nanmedian`` over the masked rows, without its masked-array
    path (a third of the feature time of one motion)."""
    b, n = a.shape
    k = np.clip(np.asarray(valid, dtype=np.int64), 0, n)
    lo, hi = np.maximum((k - 1) // 2, 0), np.minimum(k // 2, n - 1)
    if b and np.all(k == k[0]) and k[0] > 0:  # rows alike (interpolated): select, not sort
        s = np.partition(a[:, : k[0]], sorted({int(lo[0]), int(hi[0])}), axis=1)
        return 0.5 * (s[:, lo[0]] + s[:, hi[0]])
    s = np.sort(np.where(np.arange(n)[None, :] < k[:, None], a, np.inf), axis=1)
    rows = np.arange(b)
    return np.where(k > 0, 0.5 * (s[rows, lo] + s[rows, hi]), 0.0)


def _turn(u: np.ndarray) -> np.ndarray:
    """Horizontal cross product of consecutive samples, ``(b, n)`` (0 at the first sample)."""
    cross = np.zeros(u.shape[:2])
    cross[:, 1:] = u[:, :-1, 0] * u[:, 1:, 1] - u[:, :-1, 1] * u[:, 1:, 0]
    return cross


def _smooth_rows(a: np.ndarray, width: int, valid: np.ndarray) -> np.ndarray:
    """Centred moving average of width ``width`` along axis 1 within each row's valid part."""
    b, n = a.shape
    mask = np.arange(n)[None, :] < valid[:, None]
    c = np.concatenate([np.zeros((b, 1)), np.cumsum(a * mask, axis=1)], axis=1)
    cnt = np.concatenate([np.zeros((b, 1)), np.cumsum(mask, axis=1)], axis=1)
    idx = np.arange(n)
    lo = np.clip(idx - width // 2, 0, n)
    hi = np.clip(idx - width // 2 + width, 0, n)
    take = np.take  # several times faster than fancy indexing
    out = (take(c, hi, axis=1) - take(c, lo, axis=1)) / np.maximum(
        take(cnt, hi, axis=1) - take(cnt, lo, axis=1), 1
    )
    return out * mask


def features(
    X,
    config: FeatureConfig | None = None,
    *,
    rng: np.random.Generator | None = None,
    augmentation: AugmentConfig | None = None,
) -> np.ndarray:
    """Network input of one or more motions.

    Parameters
    ----------
    X : array_like (m, 3) or (b, m, 3), or sequence of (m_i, 3)
        Raw velocity commands, m/s, equally spaced in time.
    config : FeatureConfig, optional
        Resampling, normalisation and channels; the defaults when omitted.
    rng : numpy.random.Generator, optional
        Needed with ``augmentation``.
    augmentation : AugmentConfig, optional
        When given, each motion is first perturbed by :func:`augment`.

    Returns
    -------
    np.ndarray
        ``(b, n, c)`` float32.
    """
    cfg = config or FeatureConfig()
    motions = as_motion_list(X)
    if augmentation is not None:
        if rng is None:
            raise ValueError("augmentation needs rng, a seeded numpy Generator")
        motions = [augment(v, rng, augmentation) for v in motions]
    n = cfg.length
    x, valid = resample_batch(motions, cfg)
    if isinstance(motions, Prefixes):
        raw_len = motions.lengths
    else:
        raw_len = np.array([v.shape[0] for v in motions], dtype=np.int64)
    if cfg.normalise:
        x = normalise_batch(x, valid)
    if cfg.smoothing > 1:
        for c in range(3):
            x[:, :, c] = _smooth_rows(x[:, :, c], cfg.smoothing, valid)
    if cfg.channels == "velocity":
        return x.astype(np.float32)
    if cfg.normalise:
        u = x
    else:  # the extra channels are always scale-free, else they would dwarf the velocities
        mask = np.arange(n)[None, :] < valid[:, None]
        sp = (_norm(x) * mask).sum(axis=1) / np.maximum(valid, 1)
        u = x / np.where(sp > 1e-9, sp, 1.0)[:, None, None]
    hspeed = _norm(u[:, :, :2])
    turn = _turn(u) * (n / (2.0 * np.pi))
    turn[:, 0] = turn[:, 1]  # the first sample has no predecessor: repeat the next turn
    # Linear interpolation of a sparse motion puts all its turning at the raw samples; a box
    # filter spanning a few raw samples spreads it again, so the channel does not depend on
    # the sample rate; and at least _TURN_SMOOTHING samples, as stick tremor and 8-bit
    # quantisation make the per-sample turn mostly noise.
    width = np.maximum(
        2 * np.ceil(n / np.maximum(raw_len, 1)) + 1, _TURN_SMOOTHING * n / DEFAULT_LENGTH
    ).astype(int)
    for w in sorted(set(width.tolist())):  # not np.unique: its first call imports numpy.ma (35 ms)
        rows = width == w
        turn[rows] = _smooth_rows(turn[rows], int(w), valid[rows])
    out = np.empty((len(x), n, cfg.n_channels), dtype=np.float32)
    out[:, :, :3] = x
    out[:, :, 3] = hspeed
    out[:, :, 4] = turn
    if cfg.channels in ("geometric", "axis"):
        out[:, :, 5] = _relative_curvature(turn, hspeed, valid)
    if cfg.channels == "axis":
        out[:, :, 6:] = axis_channels(u, valid)
    return out


def _relative_curvature(turn: np.ndarray, hspeed: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Horizontal curvature ``(b, n)`` divided by its mean over each motion's real samples.

    ``turn`` is about ``|u|^2 dtheta`` per step, so ``turn / |u|^3`` is proportional to the
    turn per distance flown; slow samples (below 30 % of the mean horizontal speed) carry no
    reliable heading and are held at 1; the result is clipped to [-3, 3].
    """
    b, n = turn.shape
    mask = np.arange(n)[None, :] < valid[:, None]
    mean_h = (hspeed * mask).sum(axis=1) / np.maximum(mask.sum(axis=1), 1)
    slow = hspeed < 0.3 * mean_h[:, None]
    kappa = turn / np.maximum(hspeed, 1e-6) ** 3
    good = mask & ~slow & np.isfinite(kappa)
    with np.errstate(all="ignore"):  # the mean over the good samples (np.nanmean's numbers)
        mean_k = np.where(good, kappa, 0.0).sum(axis=1) / good.sum(axis=1)
    mean_k = np.where(np.isfinite(mean_k) & (np.abs(mean_k) > 1e-9), mean_k, 1.0)
    rel = np.where(good, kappa / mean_k[:, None], 1.0)
    return np.clip(rel, -3.0, 3.0) * mask
