"""Where the orbit begins (and ends): the part of a flight that circles one centre.

Input: a velocity log ``(t, v)`` (the path is integrated from it) or a position log
``(t, p)``; ``t`` s, ``v`` m/s or ``p`` m, (3,) world ENU, z up. Output: an
:class:`OrbitEstimate` -- the first and last sample of the orbit, the angle swept round its
centre, the centre and radius -- in streaming (:class:`OrbitSegmenter`, one sample per
:meth:`~OrbitSegmenter.step`, revised as the orbit reveals itself) and over arrays
(:func:`orbit_track`, :func:`orbit_span`, :func:`orbit_span_from_positions`: the same
numbers, tested equal).

Every real flight begins with a take-off and a flight to the object: a hover, a climb, a
straight or curved transit, the leg out from the object's foot. Orbiting is what none of
those do: the horizontal path sweeps a growing angle round one centre, moving across the
line to it rather than along it. The path is looked at every ``knot_interval_s`` (the
knots); at each knot, circles are fitted to trailing windows of the path (the algebraic
Kasa fit, from running sums of the moves' moments, each move between knots weighted by its
length, so any window costs the same and a hover weighs nothing), and each candidate
centre is scored on the knots before the current one:

* every move between knots earns the metres it travelled across the radius in the sense of
  the orbit, minus ``radial_weight`` times the metres it travelled along it (a hover or a
  climb earns nothing; the outward leg from the centre and a transit aimed at the object
  lose; a pilot's wandering in and out costs a little);
* a knot outside ``distance_band`` times the radius ends the orbit there;
* the orbit begins at the knot from which the earnings up to now are largest (the latest
  such knot: a hover before it is left out) and ends where they peak (a hover after it is
  left out); the candidate whose orbit earns most for the metres flown in it
  (``earnings**2 / path length``) is kept, and refined by refitting the circle to its own
  orbit.

Whether the pilot is orbiting is judged on both the sweep and the turn of the direction of
travel (:attr:`OrbitEstimate.turned_round_rad`): a sharp corner sweeps about twice as far
round a centre just inside it as it turns. :attr:`OrbitSegmenter.span` and
:func:`orbit_span` give the orbit of a whole log: the current estimate while orbiting, else
the one that had turned furthest (an orbit followed by a departure or a landing).

Boxes are orbits too: round a rounded rectangle the distance to the centre changes with
the corners, the motion stays mostly across the radius, and the distance band is wide.
Ambiguities that no test of this kind resolves: the last metres of a transit that meets
the orbit at a tangent look like a box's side, and shortly after the outward leg from the
centre the leg and the arc look like a box's corner; both resolve as the orbit goes on.

A bad sample (NaN/inf, absurd value, time not increasing) is dropped and counted, as in
:mod:`autocomplete3d.changepoints`; indices count every sample given, so they index rows of
the caller's log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from autocomplete3d.changepoints import MAX_SPEED_MPS

#: Largest plausible |coordinate| of a position sample, m (a unit or parse error beyond).
MAX_ABS_POSITION_M = 1e7
_N_MOMENTS = 10  # 1, x, y, xx, xy, yy, xxx, xxy, xyy, yyy
_BLOCK_ROWS = 16  # knots evaluated together in the array form (bounds the work arrays)


class Source(StrEnum):
    """What a log's samples are."""

    VELOCITY = "velocity"
    POSITION = "position"


def _source(source) -> Source:
    try:
        return Source(source)
    except ValueError:
        raise ValueError(f"source must be 'velocity' or 'position'; got {source!r}") from None


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class SegmentConfig:
    """Settings of the segmentation (see the module docstring).

    Attributes
    ----------
    knot_interval_s : float
        The path is examined once per this interval, s (the start is found to about it).
    min_speed_mps : float
        A move between knots slower than this (net horizontal displacement over time) is a
        hover or a climb: it neither earns nor costs.
    radial_weight : float
        Cost of a metre travelled along the radius, against a metre earned across it.
    distance_band : tuple of float
        Knots closer to the centre than ``distance_band[0]`` or farther than
        ``distance_band[1]`` times the fitted radius are not on the orbit.
    min_sweep_rad : float
        A candidate orbit sweeps at least this round its centre, rad (shorter arcs are
        pieces of straight lines or of stick jitter).
    orbit_sweep_rad : float
        Orbiting has begun once the orbit has swept this, rad.
    max_knots : int
        How many knots back the orbit's start is looked for (the look-back, about
        ``max_knots * knot_interval_s`` s).
    windows : tuple of int
        Lengths, in knots, of the trailing windows the candidate circles are fitted to.
    refinements : int
        Refits of the chosen circle to its own orbit.
    max_speed_mps : float
        Velocity samples faster than this are dropped as invalid.
    """

    knot_interval_s: float = 0.5
    min_speed_mps: float = 0.1
    radial_weight: float = 0.75
    distance_band: tuple[float, float] = (0.33, 3.0)
    min_sweep_rad: float = math.radians(30.0)
    orbit_sweep_rad: float = math.radians(60.0)
    max_knots: int = 400
    windows: tuple[int, ...] = (4, 16, 64, 256)
    refinements: int = 1
    max_speed_mps: float = MAX_SPEED_MPS

    def __post_init__(self) -> None:
        for name in ("knot_interval_s", "max_speed_mps"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0; got {value!r}")
        for name in ("min_speed_mps", "radial_weight", "min_sweep_rad", "orbit_sweep_rad"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0; got {value!r}")
        band = tuple(float(b) for b in self.distance_band)
        if len(band) != 2 or not (0 <= band[0] < 1 < band[1] < math.inf):
            raise ValueError(
                f"distance_band must be (low, high) with 0 <= low < 1 < high; got {self.distance_band!r}"
            )
        object.__setattr__(self, "distance_band", band)
        for name, least in (("max_knots", 2), ("refinements", 0)):
            value = getattr(self, name)
            if not _is_int(value) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}; got {value!r}")
        windows = tuple(self.windows)
        if not windows or not all(_is_int(w) and w >= 2 for w in windows):
            raise ValueError(f"windows must be integers >= 2; got {self.windows!r}")
        object.__setattr__(self, "windows", windows)


@dataclass(frozen=True, eq=False)
class OrbitEstimate:
    """Where the orbit is, as far as the samples so far tell.

    Attributes
    ----------
    start, end : int or None
        Stream indices of the orbit's first and last sample (``None``: no orbit yet).
    swept_rad : float
        Angle swept round the centre from ``start`` to ``end``, rad (>= 0; 0 without orbit).
    turned_rad : float
        How far the direction of travel turned from ``start`` to ``end`` in the orbit's
        sense, rad: as much as the sweep round a circle, lagging or leading it by up to a
        corner round a box; a sharp corner between two straight legs sweeps about twice as
        far round a centre just inside it as it turns.
    centre_m : np.ndarray or None
        (2,) horizontal centre, m: in a position log's own frame; for a velocity log, in the
        frame of its path integrated from 0 at its first usable sample.
    radius_m : float
        Fitted radius, m (nan without orbit).
    direction : int
        +1 anticlockwise seen from above, -1 clockwise, 0 without orbit.
    orbiting : bool
        Whether both ``swept_rad`` and ``turned_rad`` have reached the config's
        ``orbit_sweep_rad``.
    """

    start: int | None = None
    end: int | None = None
    swept_rad: float = 0.0
    turned_rad: float = 0.0
    centre_m: np.ndarray | None = None
    radius_m: float = math.nan
    direction: int = 0
    orbiting: bool = False

    @property
    def found(self) -> bool:
        """Whether any orbit (of at least ``min_sweep_rad``) was found."""
        return self.start is not None

    @property
    def turned_round_rad(self) -> float:
        """The angle the pilot has turned round the centre: the smaller of the sweep and the
        turn of the direction of travel (0 without orbit)."""
        return min(self.swept_rad, self.turned_rad)


NO_ORBIT = OrbitEstimate()


# ---------------------------------------------------------------- the path and its knots
def _moments(x, y):
    """The monomials summed for the Kasa fit."""
    xx, xy, yy = x * x, x * y, y * y
    return (x * 0.0 + 1.0, x, y, xx, xy, yy, xx * x, xx * y, x * yy, yy * y)


@dataclass(frozen=True, eq=False)
class _Knots:
    """The knots of a path: what the evaluation reads (arrays over knots)."""

    index: np.ndarray  # (m,) int, stream index of each knot's sample
    t: np.ndarray  # (m,) s
    q: np.ndarray  # (m, 2) horizontal position, m, path frame
    chord: np.ndarray  # (m,) horizontal distance from the previous knot, m (0 at the first)
    moving: np.ndarray  # (m,) bool, the move from the previous knot is not a hover
    sums: np.ndarray  # (m, 10) moment sums of the moves up to each knot (see _knots)
    heading: np.ndarray  # (m,) rad, the direction of the moves turned so far (unwrapped)
    path: np.ndarray  # (m,) m, length of the moves (hovers excluded) up to each knot
    origin: np.ndarray  # (2,) m, where q is measured from (the path's first sample)


def _knot_flags(t: np.ndarray, interval: float) -> np.ndarray:
    """Which usable samples are knots: the first, and each that enters a new interval of
    the grid ``t[0] + k * interval`` (the formula of :meth:`OrbitSegmenter.step`)."""
    if not len(t):
        return np.zeros(0, dtype=bool)
    g = np.floor((t - t[0]) / interval)
    return np.concatenate([[True], g[1:] > g[:-1]])


def _knots(index, t, q, cfg: SegmentConfig, origin) -> _Knots:
    """The knots at stream ``index`` (m,), times ``t`` (m,) s, horizontal positions ``q``
    (m, 2) m from ``origin`` (2,) m, with what :func:`_evaluate` reads of them."""
    chord = np.zeros(len(q))
    moving = np.zeros(len(q), dtype=bool)
    mom = np.zeros((len(q), _N_MOMENTS))
    if len(q) > 1:
        dq = q[1:] - q[:-1]
        chord[1:] = np.sqrt(dq[:, 0] * dq[:, 0] + dq[:, 1] * dq[:, 1])
        moving[1:] = chord[1:] >= cfg.min_speed_mps * (t[1:] - t[:-1])
        mid = (q[1:] + q[:-1]) / 2.0
        weight = np.where(moving[1:], chord[1:], 0.0)
        mom[1:] = weight[:, None] * np.column_stack(_moments(mid[:, 0], mid[:, 1]))
    # Each move between knots counts in the circle fits as its midpoint weighted by its
    # length: a hover or a climb (many samples in one place) weighs nothing.
    return _Knots(index=np.asarray(index), t=t, q=q, chord=chord, moving=moving,
                  sums=np.cumsum(mom, axis=0), heading=_heading(q, moving),
                  path=np.cumsum(np.where(moving, chord, 0.0)),
                  origin=np.asarray(origin, dtype=float))


def _heading(q: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """How far the direction of the moves between knots has turned by each knot, rad (a
    move that is a hover keeps the previous direction)."""
    turn = np.zeros(len(q))
    at = np.flatnonzero(moving)
    if len(at) > 1:
        dq = q[at] - q[at - 1]
        ang = np.arctan2(dq[:, 1], dq[:, 0])
        step = (ang[1:] - ang[:-1] + math.pi) % (2.0 * math.pi) - math.pi
        turn[at[1:]] = step
    return np.cumsum(turn)


def _knots_of(index, t, p, cfg: SegmentConfig) -> _Knots:
    """Knots of usable samples at stream ``index`` (n,), times ``t`` (n,), path ``p`` (n, 3)."""
    at = np.flatnonzero(_knot_flags(t, cfg.knot_interval_s))
    origin = p[0, :2] if len(p) else np.zeros(2)
    q = p[at, :2] - origin if len(p) else np.zeros((0, 2))
    return _knots(np.asarray(index)[at], t[at], q, cfg, origin)


# ---------------------------------------------------------------- the evaluation
def _kasa(d: np.ndarray):
    """Centres (..., 2), radii (...) and validity of the Kasa circle fit from moment sums
    ``d`` (..., 10) of a window (centred moments, so the window's mean is the origin)."""
    n, sx, sy, sxx, sxy, syy, sxxx, sxxy, sxyy, syyy = np.moveaxis(d, -1, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        xm, ym = sx / n, sy / n
        suu = sxx - n * xm * xm
        suv = sxy - n * xm * ym
        svv = syy - n * ym * ym
        suuu = sxxx - 3.0 * xm * sxx + 2.0 * n * xm * xm * xm
        svvv = syyy - 3.0 * ym * syy + 2.0 * n * ym * ym * ym
        suuv = sxxy - 2.0 * xm * sxy - ym * sxx + 2.0 * n * xm * xm * ym
        suvv = sxyy - 2.0 * ym * sxy - xm * syy + 2.0 * n * xm * ym * ym
        det = suu * svv - suv * suv
        spread = suu + svv
        r1 = 0.5 * (suuu + suvv)
        r2 = 0.5 * (suuv + svvv)
        a = (r1 * svv - r2 * suv) / det
        b = (suu * r2 - suv * r1) / det
        r = np.sqrt(a * a + b * b + spread / n)
    ok = (det > 1e-9 * spread * spread) & (spread > 0) & np.isfinite(r)
    return np.stack([a + xm, b + ym], axis=-1), r, ok


def _revcumsum(x: np.ndarray) -> np.ndarray:
    """Sums from each column to the last: sequential from the end of every row, so a row
    gives the same numbers whatever columns of zeros follow it."""
    return np.cumsum(x[:, ::-1], axis=1)[:, ::-1]


def _scan(kn: _Knots, c0: int, c1: int, k, lo, a, centre, radius, ok, cfg: SegmentConfig):
    with np.errstate(invalid="ignore", over="ignore"):
        return _scan_rows(kn, c0, c1, k, lo, a, centre, radius, ok, cfg)


def _scan_rows(kn: _Knots, c0: int, c1: int, k, lo, a, centre, radius, ok, cfg: SegmentConfig):
    """Score the candidate circles (``centre`` (r, 2), ``radius`` (r,)) of rows ending at
    knot ``k`` (r,), looking back to knot ``lo`` (r,), on knot columns ``c0..c1``; ``a``
    (r,) starts the window whose sweep sets the orbit's sense. Returns per row: start and
    end knots, sweep to the end, score, sense, and whether the row holds an orbit.

    Column ``j`` is knot ``c0 + j``; move ``i`` is the one into column ``i + 1``. Sums run
    from each row's last column backwards (the moves after its knot are zeros), so a row
    gives the same numbers whatever other rows share the block."""
    nr, ncol = len(k), c1 - c0 + 1
    kr, lor, ar = (np.asarray(x)[:, None] - c0 for x in (k, lo, a))
    rel = kn.q[None, c0:c1 + 1, :] - centre[:, None, :]
    rx, ry = rel[..., 0], rel[..., 1]
    d = np.sqrt(rx * rx + ry * ry)
    th = np.arctan2(ry, rx)
    i = np.arange(ncol - 1)[None, :]
    inside = (i >= lor) & (i < kr)  # the move belongs to the row
    moving = inside & kn.moving[None, c0 + 1:c1 + 1]
    dth = (th[:, 1:] - th[:, :-1] + math.pi) % (2.0 * math.pi) - math.pi
    dth = np.where(moving, dth, 0.0)
    turn = np.concatenate([_revcumsum(dth), np.zeros((nr, 1))], axis=1)  # sweep from column j
    sense = np.where(np.take_along_axis(turn, ar, axis=1) >= 0.0, 1.0, -1.0)
    lo_b, hi_b = cfg.distance_band
    band = (d >= lo_b * radius[:, None]) & (d <= hi_b * radius[:, None])
    dbar = 0.5 * (d[:, 1:] + d[:, :-1])
    # a move longer than the distance to the centre passes too near it to sweep round it
    band_ok = band[:, 1:] & band[:, :-1] & (kn.chord[None, c0 + 1:c1 + 1] <= dbar)
    earn = np.where(moving, sense * dth * dbar - cfg.radial_weight * np.abs(d[:, 1:] - d[:, :-1]),
                    0.0)
    blocked = (inside & ~band_ok) | (i == lor - 1)  # off the orbit, or before the look-back
    earn = np.where(blocked, -np.inf, earn)
    # e[:, j]: what the orbit begun at column j earns up to the row's knot (0 at it)
    e = np.concatenate([_revcumsum(earn), np.zeros((nr, 1))], axis=1)
    jj = np.arange(ncol)[None, :]
    e = np.where((jj >= lor) & (jj <= kr), e, -np.inf)
    start = ncol - 1 - np.argmax(e[:, ::-1], axis=1)  # the latest best start
    rows = np.arange(nr)
    best = e[rows, start]
    valid = ok & (start < kr[:, 0]) & np.isfinite(best) & (best > 0.0)
    span = (jj >= start[:, None]) & (jj <= kr)
    end = np.argmin(np.where(span, e, np.inf), axis=1)  # earnings peak (earliest)
    sweep = sense[:, 0] * (turn[rows, start] - turn[rows, end])
    length = kn.path[np.asarray(k)] - kn.path[c0 + start]
    with np.errstate(invalid="ignore", divide="ignore"):
        score = np.where(valid & (length > 0), best * best / length, -np.inf)
    return start + c0, end + c0, sweep, score, sense[:, 0], valid


def _evaluate(kn: _Knots, rows: np.ndarray, cfg: SegmentConfig) -> dict[str, np.ndarray]:
    """The estimate at each knot of ``rows`` (sorted): arrays over the rows."""
    nr = len(rows)
    out = {
        "start": np.full(nr, -1), "end": np.full(nr, -1), "sweep": np.zeros(nr),
        "centre": np.full((nr, 2), np.nan), "radius": np.full(nr, np.nan),
        "sense": np.zeros(nr),
    }
    windows = np.asarray(cfg.windows)
    for b0 in range(0, nr, _BLOCK_ROWS):
        k = np.asarray(rows[b0:b0 + _BLOCK_ROWS])
        lo = np.maximum(0, k - cfg.max_knots)
        usable = k - lo >= 2
        if not usable.any():
            continue
        k, lo, sel = k[usable], lo[usable], b0 + np.flatnonzero(usable)
        c0, c1 = int(lo.min()), int(k.max())
        # candidates: circles fitted to trailing windows (those longer than the look-back
        # are one and the same, and scanned once)
        a = np.maximum(lo[:, None], k[:, None] - windows[None, :])  # (r, w)
        reached = a == lo[:, None]
        keep = np.ones(a.shape, dtype=bool)
        keep[:, 1:] = ~reached[:, :-1]
        row, col = np.nonzero(keep)
        kk, ll, aa = k[row], lo[row], a[row, col]
        centre, radius, ok = _kasa(kn.sums[kk] - kn.sums[aa])
        s, e, sw, score, sense, valid = _scan(kn, c0, c1, kk, ll, aa, centre, radius, ok, cfg)
        grid = np.full(a.shape, -np.inf)
        grid[row, col] = np.where(valid & (sw >= cfg.min_sweep_rad), score, -np.inf)
        where = np.full(a.shape, -1)
        where[row, col] = np.arange(len(row))
        pick = np.argmax(grid, axis=1)
        flat = where[np.arange(len(k)), pick]
        best = {"start": s[flat], "end": e[flat], "sweep": sw[flat],
                "score": grid[np.arange(len(k)), pick], "centre": centre[flat],
                "radius": radius[flat], "sense": sense[flat]}
        for _ in range(cfg.refinements):
            live = np.isfinite(best["score"])
            if not live.any():
                break
            aa = np.where(live, best["start"], lo)
            centre, radius, ok = _kasa(kn.sums[k] - kn.sums[aa])
            s, e, sw, score, sense, valid = _scan(kn, c0, c1, k, lo, aa, centre, radius,
                                                  ok & live, cfg)
            better = valid & (sw >= cfg.min_sweep_rad) & (score > best["score"])
            if not better.any():
                break
            for name, value in (("start", s), ("end", e), ("sweep", sw), ("score", score),
                                ("centre", centre), ("radius", radius), ("sense", sense)):
                pick_new = better[:, None] if value.ndim == 2 else better
                best[name] = np.where(pick_new, value, best[name])
        found = np.isfinite(best["score"])
        out["start"][sel] = np.where(found, best["start"], -1)
        out["end"][sel] = np.where(found, best["end"], -1)
        out["sweep"][sel] = np.where(found, best["sweep"], 0.0)
        out["centre"][sel] = np.where(found[:, None], best["centre"] + kn.origin, np.nan)
        out["radius"][sel] = np.where(found, best["radius"], np.nan)
        out["sense"][sel] = np.where(found, best["sense"], 0.0)
    return out


def _turned(kn: _Knots, ev: dict[str, np.ndarray]) -> np.ndarray:
    """The turn of the direction of travel over each row's orbit, in its sense: from the
    first move of the orbit to its last (the turn into the orbit is not part of it)."""
    s, e = ev["start"], ev["end"]
    ok = s >= 0
    turn = np.zeros(len(s))
    first = np.minimum(s[ok] + 1, e[ok])
    turn[ok] = ev["sense"][ok] * (kn.heading[e[ok]] - kn.heading[first])
    return turn


def _estimate(kn: _Knots, ev: dict[str, np.ndarray], i: int, cfg: SegmentConfig) -> OrbitEstimate:
    s = int(ev["start"][i])
    if s < 0:
        return NO_ORBIT
    sweep = float(ev["sweep"][i])
    turned = float(_turned(kn, ev)[i])
    return OrbitEstimate(
        start=int(kn.index[s]), end=int(kn.index[int(ev["end"][i])]), swept_rad=sweep,
        turned_rad=turned, centre_m=ev["centre"][i].copy(), radius_m=float(ev["radius"][i]),
        direction=int(ev["sense"][i]),
        orbiting=bool(min(sweep, turned) >= cfg.orbit_sweep_rad),
    )


# ---------------------------------------------------------------- streaming
class OrbitSegmenter:
    """Streaming segmentation: :meth:`step` takes one sample and returns the estimate.

    Parameters
    ----------
    source : Source or str
        ``"velocity"`` (samples are velocities, m/s; the path is integrated from them) or
        ``"position"`` (samples are positions, m).
    config : SegmentConfig, optional

    The estimate is revised at every knot (the first usable sample and every
    ``knot_interval_s`` after it) and held in between; between knots a step costs a few
    additions.
    """

    def __init__(self, source: Source | str = Source.VELOCITY,
                 config: SegmentConfig | None = None) -> None:
        self.source = _source(source)
        self.config = config or SegmentConfig()
        self.reset()

    def reset(self) -> None:
        """Forget everything (indices restart at 0)."""
        self.n_seen = 0
        self.dropped = 0
        self.estimate = NO_ORBIT
        #: the estimate that had turned furthest round its centre so far (the earliest of equals)
        self.best = NO_ORBIT
        self._t0 = math.nan
        self._last_t = -math.inf
        self._grid = -math.inf
        self._prev: tuple[float, float, float] | None = None
        self._p = [0.0, 0.0, 0.0]
        self._origin: tuple[float, float] | None = None
        self._index: list[int] = []
        self._t: list[float] = []
        self._q: list[tuple[float, float]] = []

    def _accept(self, t, x) -> tuple[float, float, float, float] | None:
        try:
            tf = float(t)
            if isinstance(x, np.ndarray) and x.size != 3:
                raise ValueError("not a 3-vector")
            a, b, c = (float(u) for u in np.asarray(x, dtype=float).reshape(-1))
        except (TypeError, ValueError):
            return None
        if not (math.isfinite(tf) and tf > self._last_t and math.isfinite(a)
                and math.isfinite(b) and math.isfinite(c)):
            return None
        if self.source is Source.VELOCITY:
            if math.sqrt(a * a + b * b + c * c) > self.config.max_speed_mps:
                return None
        elif max(abs(a), abs(b), abs(c)) > MAX_ABS_POSITION_M:
            return None
        return tf, a, b, c

    def step(self, t: float, x) -> OrbitEstimate:
        """Feed one sample (``x``: velocity m/s or position m, (3,)); return the estimate."""
        index = self.n_seen
        self.n_seen += 1
        sample = self._accept(t, x)
        if sample is None:
            self.dropped += 1
            return self.estimate
        tf, a, b, c = sample
        if self.source is Source.VELOCITY:
            if self._prev is not None:
                dt = tf - self._last_t
                pa, pb, pc = self._prev
                self._p = [self._p[0] + dt * (a + pa) / 2.0, self._p[1] + dt * (b + pb) / 2.0,
                           self._p[2] + dt * (c + pc) / 2.0]
            self._prev = (a, b, c)
        else:
            self._p = [a, b, c]
        if self._origin is None:
            self._origin = (self._p[0], self._p[1])
            self._t0 = tf
        self._last_t = tf
        grid = math.floor((tf - self._t0) / self.config.knot_interval_s)
        if grid > self._grid:
            self._grid = grid
            self._index.append(index)
            self._t.append(tf)
            self._q.append((self._p[0] - self._origin[0], self._p[1] - self._origin[1]))
            self._evaluate()
        return self.estimate

    @property
    def span(self) -> OrbitEstimate:
        """The orbit of the log so far: the current estimate while orbiting, else the one
        that had turned furthest (an orbit followed by a departure or a landing)."""
        return self.estimate if self.estimate.orbiting else self.best

    def _evaluate(self) -> None:
        kn = self._knots()
        ev = _evaluate(kn, np.array([len(kn.t) - 1]), self.config)
        self.estimate = _estimate(kn, ev, 0, self.config)
        if self.estimate.found and self.estimate.turned_round_rad > self.best.turned_round_rad:
            self.best = self.estimate

    def _knots(self) -> _Knots:
        return _knots(np.asarray(self._index), np.asarray(self._t), np.asarray(self._q),
                      self.config, self._origin)


# ---------------------------------------------------------------- arrays
@dataclass(frozen=True, eq=False)
class OrbitTrack:
    """The estimates a :class:`OrbitSegmenter` gives over a whole log, knot by knot.

    Attributes
    ----------
    knots : np.ndarray
        (m,) stream indices of the samples at which the estimate is revised.
    start, end : np.ndarray
        (m,) stream indices of the orbit's first and last sample at each knot (-1: none).
    swept_rad, turned_rad : np.ndarray
        (m,) angle swept from ``start`` to ``end`` and turn of the direction of travel, rad.
    centre_m : np.ndarray
        (m, 2) centres (nan: none).  radius_m : (m,) m.  direction : (m,) +1, -1 or 0.
    n_samples, dropped : int
        Samples given and samples dropped as bad.
    config : SegmentConfig
    """

    knots: np.ndarray
    start: np.ndarray
    end: np.ndarray
    swept_rad: np.ndarray
    turned_rad: np.ndarray
    centre_m: np.ndarray
    radius_m: np.ndarray
    direction: np.ndarray
    n_samples: int
    dropped: int
    config: SegmentConfig

    def at(self, i: int) -> OrbitEstimate:
        """The estimate after stream index ``i`` (what :meth:`OrbitSegmenter.step` returned)."""
        j = int(np.searchsorted(self.knots, i, side="right")) - 1
        if j < 0 or self.start[j] < 0:
            return NO_ORBIT
        sweep, turned = float(self.swept_rad[j]), float(self.turned_rad[j])
        return OrbitEstimate(
            start=int(self.start[j]), end=int(self.end[j]), swept_rad=sweep, turned_rad=turned,
            centre_m=self.centre_m[j].copy(), radius_m=float(self.radius_m[j]),
            direction=int(self.direction[j]),
            orbiting=bool(min(sweep, turned) >= self.config.orbit_sweep_rad),
        )

    @property
    def turned_round_rad(self) -> np.ndarray:
        """(m,) the smaller of the sweep and the turn at each knot (see :class:`OrbitEstimate`)."""
        return np.minimum(self.swept_rad, self.turned_rad)

    @property
    def final(self) -> OrbitEstimate:
        """The estimate after the last sample."""
        return self.at(self.n_samples - 1)

    @property
    def span(self) -> OrbitEstimate:
        """:attr:`OrbitSegmenter.span` after the last sample: the final estimate while
        orbiting, else the one that had turned furthest (the earliest of equals)."""
        final = self.final
        if final.orbiting:
            return final
        turned = np.where(self.start >= 0, self.turned_round_rad, -np.inf)
        if not len(turned) or not np.isfinite(turned.max()) or turned.max() <= 0.0:
            return NO_ORBIT
        return self.at(int(self.knots[int(np.argmax(turned))]))


def usable_samples(t, x, source: Source | str = Source.VELOCITY,
                   config: SegmentConfig | None = None) -> np.ndarray:
    """Which samples of ``t`` (n,), ``x`` (n, 3) a :class:`OrbitSegmenter` keeps."""
    src = _source(source)
    cfg = config or SegmentConfig()
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float)
    if x.shape != (len(t), 3):
        raise ValueError(f"samples must be (n, 3) with n = len(t) = {len(t)}; got {x.shape}")
    with np.errstate(invalid="ignore", over="ignore"):
        ok = np.isfinite(t) & np.all(np.isfinite(x), axis=1)
        if src is Source.VELOCITY:
            speed = np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1] + x[:, 2] * x[:, 2])
            ok &= speed <= cfg.max_speed_mps
        else:
            ok &= np.max(np.abs(x), axis=1) <= MAX_ABS_POSITION_M
    clock = np.maximum.accumulate(np.where(ok, t, -np.inf)) if len(t) else t
    before = np.concatenate(([-np.inf], clock[:-1]))
    return ok & (t > before)


def path_from_samples(t: np.ndarray, x: np.ndarray, source: Source) -> np.ndarray:
    """The path (n, 3) m of usable samples: a position log as given; a velocity log
    integrated by the trapezoidal rule from 0 (the additions of :meth:`OrbitSegmenter.step`)."""
    if source is Source.POSITION or not len(t):
        return np.array(x, dtype=float)
    inc = (t[1:] - t[:-1])[:, None] * (x[1:] + x[:-1]) / 2.0
    return np.concatenate([np.zeros((1, 3)), np.cumsum(inc, axis=0)])


def orbit_track(t, x, source: Source | str = Source.VELOCITY,
                config: SegmentConfig | None = None, rows=None) -> OrbitTrack:
    """What an :class:`OrbitSegmenter` fed ``t`` (n,), ``x`` (n, 3) estimates at every knot,
    vectorised (the same numbers; tested). ``rows``: positions among the knots to evaluate
    (all by default; the others are left as 'no orbit')."""
    src = _source(source)
    cfg = config or SegmentConfig()
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float)
    keep = usable_samples(t, x, src, cfg)
    index = np.flatnonzero(keep)
    kn = _knots_of(index, t[index], path_from_samples(t[index], x[index], src), cfg)
    m = len(kn.t)
    rows = np.arange(m) if rows is None else np.asarray(rows, dtype=int)
    ev = _evaluate(kn, rows, cfg)
    start = np.full(m, -1)
    end = np.full(m, -1)
    sweep = np.zeros(m)
    turned = np.zeros(m)
    centre = np.full((m, 2), np.nan)
    radius = np.full(m, np.nan)
    sense = np.zeros(m, dtype=int)
    hit = ev["start"] >= 0
    r = rows[hit]
    start[r] = kn.index[ev["start"][hit]]
    end[r] = kn.index[ev["end"][hit]]
    sweep[r] = ev["sweep"][hit]
    turned[r] = _turned(kn, ev)[hit]
    centre[r] = ev["centre"][hit]
    radius[r] = ev["radius"][hit]
    sense[r] = ev["sense"][hit]
    return OrbitTrack(knots=kn.index, start=start, end=end, swept_rad=sweep, turned_rad=turned,
                      centre_m=centre,
                      radius_m=radius, direction=sense, n_samples=len(t),
                      dropped=int(len(t) - len(index)), config=cfg)


def orbit_span(t, v, config: SegmentConfig | None = None) -> OrbitEstimate:
    """The orbit of a velocity log ``t`` (n,) s, ``v`` (n, 3) m/s: what
    :attr:`OrbitSegmenter.span` is after its last sample -- the final estimate if the pilot
    is still orbiting (only the last knot is evaluated), else the estimate that had turned
    furthest round its centre (every knot is)."""
    return _final(t, v, Source.VELOCITY, config)


def orbit_span_from_positions(t, p, config: SegmentConfig | None = None) -> OrbitEstimate:
    """:func:`orbit_span` of a position log ``t`` (n,) s, ``p`` (n, 3) m."""
    return _final(t, p, Source.POSITION, config)


def _final(t, x, source: Source, config: SegmentConfig | None) -> OrbitEstimate:
    cfg = config or SegmentConfig()
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float)
    keep = usable_samples(t, x, source, cfg)
    index = np.flatnonzero(keep)
    kn = _knots_of(index, t[index], path_from_samples(t[index], x[index], source), cfg)
    if not len(kn.t):
        return NO_ORBIT
    ev = _evaluate(kn, np.array([len(kn.t) - 1]), cfg)
    final = _estimate(kn, ev, 0, cfg)
    if final.orbiting:
        return final
    ev = _evaluate(kn, np.arange(len(kn.t)), cfg)
    turned = np.where(ev["start"] >= 0, np.minimum(ev["sweep"], _turned(kn, ev)), -np.inf)
    if not np.isfinite(turned.max()) or turned.max() <= 0.0:
        return NO_ORBIT
    return _estimate(kn, ev, int(np.argmax(turned)), cfg)


class LazyOrbitTrack:
    """The estimates of :func:`orbit_track` for one log, each knot evaluated when first
    asked for (with the following ones, in blocks): for readers that need the estimate at a
    few samples of many logs (the recogniser's decisions in :func:`recognise.recognise_many`).
    """

    def __init__(self, t, x, source: Source | str = Source.VELOCITY,
                 config: SegmentConfig | None = None) -> None:
        self.source = _source(source)
        self.config = config or SegmentConfig()
        t = np.asarray(t, dtype=float).reshape(-1)
        x = np.asarray(x, dtype=float)
        keep = usable_samples(t, x, self.source, self.config)
        index = np.flatnonzero(keep)
        self._kn = _knots_of(index, t[index], path_from_samples(t[index], x[index], self.source),
                             self.config)
        m = len(self._kn.t)
        self._done = np.zeros(m, dtype=bool)
        self._hinted: np.ndarray | None = None
        self._ev = {"start": np.full(m, -1), "end": np.full(m, -1), "sweep": np.zeros(m),
                    "centre": np.full((m, 2), np.nan), "radius": np.full(m, np.nan),
                    "sense": np.zeros(m)}

    @property
    def knots(self) -> np.ndarray:
        """(m,) stream indices of the knots (where the estimate is revised)."""
        return self._kn.index

    def hint(self, indices) -> None:
        """Stream indices likely to be asked for (sorted): knots are evaluated with the next
        of these, rather than with the knots that follow."""
        j = np.searchsorted(self._kn.index, np.asarray(indices, dtype=np.int64), side="right") - 1
        self._hinted = np.unique(j[j >= 0])

    def at(self, i: int) -> OrbitEstimate:
        """The estimate after stream index ``i``."""
        j = int(np.searchsorted(self._kn.index, i, side="right")) - 1
        if j < 0:
            return NO_ORBIT
        if not self._done[j]:
            hinted = self._hinted
            if hinted is None:
                rows = np.arange(j, min(j + _BLOCK_ROWS, len(self._done)))
            else:  # the next hinted knots, and the next few (a reader walking knot by knot)
                rows = np.union1d(np.arange(j, min(j + 4, len(self._done))),
                                  hinted[hinted > j])[:_BLOCK_ROWS]
            rows = rows[~self._done[rows]]
            ev = _evaluate(self._kn, rows, self.config)
            for name, value in ev.items():
                self._ev[name][rows] = value
            self._done[rows] = True
        return _estimate(self._kn, {k: v[j:j + 1] for k, v in self._ev.items()}, 0, self.config)
