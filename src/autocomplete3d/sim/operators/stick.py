"""A radio transmitter's sticks and a logger's clock: what lies between a hand and a log.

Sticks: each hand deflection passes through the same-stick cross-coupling (a thumb moves on
an arc, so pushing one axis of a stick leaks into the other axis of that stick), the dead
zone and the expo curve, and is quantised. Which axes share a stick is the stick *mode*:

* mode 2 (the common one): left stick throttle (up) and yaw, right stick pitch (forward)
  and roll (left);
* mode 1: left stick pitch (forward) and yaw, right stick throttle (up) and roll (left).

Expo is the radio's ``(1 - e) x + e x^3``: softer round the centre, full at the ends. A
pilot who knows the radio deflects the stick by the inverse of the curve to get the command
wanted, so the curve shapes its noise, not its intent.

Logs: :class:`LogParams` sample the command at a nominal rate with timing jitter and
dropped samples (:func:`log_times`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "CHANNELS",
    "STICK_MODES",
    "StickParams",
    "stick_pairs",
    "expo",
    "inverse_expo",
    "deadzone",
    "inverse_deadzone",
    "stick_from_hand",
    "LogParams",
    "log_times",
]

#: Stick channels in the order of a body command: forward, left, up, yaw (left).
CHANNELS = ("forward", "left", "up", "yaw")
STICK_MODES = (1, 2)
_FWD, _LEFT, _UP, _YAW = range(4)


def stick_pairs(mode: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The channel indices sharing the left and the right stick in ``mode`` (1 or 2)."""
    if mode == 2:
        return (_UP, _YAW), (_FWD, _LEFT)
    if mode == 1:
        return (_FWD, _YAW), (_UP, _LEFT)
    raise ValueError(f"stick mode must be 1 or 2, got {mode!r}")


def expo(x, e: float) -> np.ndarray:
    """The radio's expo curve of deflections ``x`` in [-1, 1]: ``(1 - e) x + e x^3``."""
    x = np.asarray(x, dtype=float)
    return (1.0 - e) * x + e * x * x * x


def inverse_expo(y, e: float) -> np.ndarray:
    """The deflection (in [-1, 1]) whose expo is ``y`` (in [-1, 1]); Cardano's root."""
    y = np.clip(np.asarray(y, dtype=float), -1.0, 1.0)
    if e <= 1e-9:
        return y
    # e x^3 + (1 - e) x - y = 0 has one real root for 0 <= e <= 1.
    p, q = (1.0 - e) / e, -y / e
    disc = np.sqrt(q * q / 4.0 + p * p * p / 27.0)
    return np.cbrt(-q / 2.0 + disc) + np.cbrt(-q / 2.0 - disc)


def deadzone(x, dz: float, rescale: bool = True) -> np.ndarray:
    """Zero inside ``|x| < dz``; outside, ``x`` moved towards 0 by ``dz`` and (``rescale``)
    stretched so full deflection stays 1."""
    x = np.asarray(x, dtype=float)
    out = np.sign(x) * np.maximum(np.abs(x) - dz, 0.0)
    return out / (1.0 - dz) if rescale else out


def inverse_deadzone(y, dz: float, rescale: bool = True) -> np.ndarray:
    """The smallest deflection past the dead zone that gives ``y`` (0 stays 0)."""
    y = np.asarray(y, dtype=float)
    mag = np.abs(y) * ((1.0 - dz) if rescale else 1.0)
    return np.where(y == 0.0, 0.0, np.sign(y) * (mag + dz))


@dataclass(frozen=True)
class StickParams:
    """A transmitter and the way one pilot holds it.

    Parameters
    ----------
    mode : 1 or 2 (which channels share a stick, see the module docstring).
    expo : expo of every channel, 0 (linear) to 1.
    deadzone : dead zone, fraction of full deflection.
    rescale_deadzone : whether the output is stretched past the dead zone.
    coupling : leak of a stick's other axis into each channel, fraction (forward, left,
        up, yaw); signed.
    arc_coupling : leak proportional to the square of the other axis (the thumb's arc).
    bits : resolution of each channel, bits.
    """

    mode: int = 2
    expo: float = 0.0
    deadzone: float = 0.03
    rescale_deadzone: bool = True
    coupling: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    arc_coupling: float = 0.0
    bits: int = 10

    def __post_init__(self) -> None:
        stick_pairs(self.mode)
        if not 0.0 <= self.expo <= 1.0:
            raise ValueError(f"expo must be in [0, 1], got {self.expo!r}")
        if not 0.0 <= self.deadzone < 0.5:
            raise ValueError(f"deadzone must be in [0, 0.5), got {self.deadzone!r}")
        c = tuple(float(v) for v in self.coupling)
        if len(c) != 4 or not all(math.isfinite(v) and abs(v) <= 0.5 for v in c):
            raise ValueError(f"coupling must be 4 numbers in [-0.5, 0.5], got {self.coupling!r}")
        object.__setattr__(self, "coupling", c)
        if not (math.isfinite(self.arc_coupling) and abs(self.arc_coupling) <= 0.5):
            raise ValueError(f"arc_coupling must be in [-0.5, 0.5], got {self.arc_coupling!r}")
        if not 4 <= int(self.bits) <= 16:
            raise ValueError(f"bits must be in 4-16, got {self.bits!r}")
        object.__setattr__(self, "bits", int(self.bits))
        object.__setattr__(self, "mode", int(self.mode))

    @staticmethod
    def random(rng: np.random.Generator | int, mode: int | None = None) -> StickParams:
        """A transmitter as pilots set them up: either mode (mode 2 three times in four),
        expo 0-0.6, dead zone 0-8 %, coupling up to 12 % each way."""
        gen = np.random.default_rng(rng)
        m = (2 if gen.uniform() < 0.75 else 1) if mode is None else int(mode)
        return StickParams(
            mode=m,
            expo=float(gen.choice([0.0, gen.uniform(0.1, 0.6)])),
            deadzone=float(gen.uniform(0.0, 0.08)),
            rescale_deadzone=bool(gen.uniform() < 0.7),
            coupling=tuple(float(v) for v in gen.uniform(-0.12, 0.12, 4)),
            arc_coupling=float(gen.uniform(-0.1, 0.1)),
            bits=int(gen.choice([8, 10, 11])),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["coupling"] = list(self.coupling)
        return d

    @staticmethod
    def from_dict(d: dict) -> StickParams:
        return StickParams(**{**d, "coupling": tuple(d.get("coupling", (0, 0, 0, 0)))})


def stick_from_hand(hand, params: StickParams) -> np.ndarray:
    """Channel outputs (4,) in [-1, 1] for hand deflections ``hand`` (4,) (forward, left, up,
    yaw): same-stick coupling, clipping, dead zone, expo, quantisation."""
    x = np.clip(np.asarray(hand, dtype=float), -1.0, 1.0)
    y = x.copy()
    c = params.coupling
    for a, b in stick_pairs(params.mode):
        y[a] = x[a] + c[a] * x[b] + params.arc_coupling * x[b] * x[b]
        y[b] = x[b] + c[b] * x[a] + params.arc_coupling * x[a] * x[a]
    y = np.clip(y, -1.0, 1.0)
    out = expo(deadzone(y, params.deadzone, params.rescale_deadzone), params.expo)
    half = ((1 << params.bits) - 1) / 2.0
    return np.clip(np.round(out * half) / half, -1.0, 1.0)


# ------------------------------------------------------------------------------ logging
@dataclass(frozen=True)
class LogParams:
    """How the command is logged.

    Parameters
    ----------
    rate_hz : nominal rate, Hz (1-200).
    jitter : standard deviation of each timestamp's jitter, fraction of the period (< 0.3,
        so the order is kept).
    drop_prob : chance that a sample starts a run of dropped samples.
    drop_run : mean length of such a run, samples (>= 1).
    """

    rate_hz: float = 20.0
    jitter: float = 0.0
    drop_prob: float = 0.0
    drop_run: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 200.0):
            raise ValueError(f"rate_hz must be in [1, 200], got {self.rate_hz!r}")
        if not 0.0 <= self.jitter < 0.3:
            raise ValueError(f"jitter must be in [0, 0.3), got {self.jitter!r}")
        if not 0.0 <= self.drop_prob <= 0.2:
            raise ValueError(f"drop_prob must be in [0, 0.2], got {self.drop_prob!r}")
        if not (math.isfinite(self.drop_run) and self.drop_run >= 1.0):
            raise ValueError(f"drop_run must be >= 1, got {self.drop_run!r}")

    @property
    def exact(self) -> bool:
        """Whether every sample is logged exactly on the nominal clock."""
        return self.jitter == 0.0 and self.drop_prob == 0.0

    @staticmethod
    def random(rng: np.random.Generator | int) -> LogParams:
        """A logger: 10-100 Hz (log-uniform), jitter up to 15 % of the period, up to 3 % of
        samples starting a run of 1-3 dropped ones."""
        gen = np.random.default_rng(rng)
        return LogParams(
            rate_hz=float(np.exp(gen.uniform(math.log(10.0), math.log(100.0)))),
            jitter=float(gen.uniform(0.0, 0.15)),
            drop_prob=float(gen.uniform(0.0, 0.03)),
            drop_run=float(gen.uniform(1.0, 3.0)),
        )

    def to_dict(self) -> dict:
        return asdict(self)


def log_times(rng: np.random.Generator, t0: float, t_end: float, params: LogParams
              ) -> np.ndarray:
    """Logged timestamps (k,) s in ``[t0, t_end]``, strictly increasing: the nominal clock
    ``t0 + i / rate`` with jitter, minus the dropped runs (the first sample is always kept)."""
    dt = 1.0 / params.rate_hz
    n = int(math.floor((t_end - t0) / dt + 1e-9)) + 1
    t = t0 + dt * np.arange(n)
    if params.jitter > 0.0:
        t = t + params.jitter * dt * rng.standard_normal(n)
        t[0] = t0
    keep = np.ones(n, dtype=bool)
    if params.drop_prob > 0.0:
        starts = np.flatnonzero(rng.uniform(size=n) < params.drop_prob)
        runs = 1 + rng.poisson(params.drop_run - 1.0, size=len(starts))
        for s, r in zip(starts, runs, strict=True):
            keep[max(s, 1):s + r] = False
    t = np.clip(t[keep], t0, t_end)
    return t[np.concatenate([[True], np.diff(t) > 1e-9])]
