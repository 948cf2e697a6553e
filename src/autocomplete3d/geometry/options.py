"""What a helix fit is given: a partial motion (checked by :func:`check_motion`) and how to
fit it (:class:`FitOptions`, validated when made)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from autocomplete3d.geometry.priors import (
    CONE_SLOPE_EVIDENCE,
    CONE_SLOPE_PRIOR,
    MAX_CONE_SLOPE,
    TILT_PRIOR_RAD,
)
from autocomplete3d.geometry.reliability import ReliabilityConfig
from autocomplete3d.types import check_times

__all__ = ["DEFAULT_CONE_MODEL", "MAX_ABS_COORD_M", "MIN_POINTS", "FitOptions", "check_motion"]

#: Cone radius model used when none is given; chosen by benchmarks/bench_fit.py (--cone-models).
DEFAULT_CONE_MODEL = "linear"
METHODS = ("trf", "lm", "dogbox")
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
CONE_MODELS = ("linear", "exponential")

#: Fewest samples accepted by the fitters.
MIN_POINTS = 8
#: Coordinates beyond this (m) are a unit or parsing mistake, not a flight.
MAX_ABS_COORD_M = 1e7


def check_motion(t: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate a partial motion; return float copies of ``t`` (n,) s and ``positions`` (n, 3) m."""
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if len(x) < MIN_POINTS:
        raise ValueError(f"need at least {MIN_POINTS} samples to fit a helix, got {len(x)}")
    t = check_times(t, len(x)).copy()
    if not np.all(np.isfinite(x)):
        bad = int(np.argmax(~np.all(np.isfinite(x), axis=1)))
        raise ValueError(f"positions contain NaN or infinite values (first at sample {bad})")
    big = float(np.max(np.abs(x)))
    if big > MAX_ABS_COORD_M:
        raise ValueError(f"positions are implausibly large (|coordinate| = {big:.3g} m > {MAX_ABS_COORD_M:g} m)")
    c = x - x.mean(axis=0)
    sv = np.linalg.svd(c, compute_uv=False)
    if sv[0] < 1e-6 * math.sqrt(len(x)):
        raise ValueError("the positions are all (nearly) the same point: there is no motion to fit")
    if sv[1] < 1e-6 * sv[0]:
        raise ValueError("the positions are collinear: a straight line is not an orbit")
    return t.copy(), x.copy()


def _integer(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


def _real(value: object) -> float:
    """``value`` as a float, NaN if it is not a real number (so a range check rejects it)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        return math.nan
    return float(value)


def _vector3(value: object) -> np.ndarray | None:
    """``value`` as a finite (3,) float array, ``None`` if it is not one."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (3,) and np.all(np.isfinite(v)) else None


@dataclass(frozen=True)
class FitOptions:
    """How :func:`~autocomplete3d.geometry.fit.fit_helix` fits (validated when made).

    Parameters
    ----------
    method : ``"trf"``, ``"lm"`` or ``"dogbox"`` (SciPy ``least_squares``).
    loss : ``"linear"``, ``"soft_l1"``, ``"huber"``, ``"cauchy"`` or ``"arctan"``, SciPy's
        functions applied to each sample's 3D distance (not per coordinate), with the scale
        set to the median distance after a first plain pass.
    cone_model : ``"linear"`` or ``"exponential"`` cone radius.
    n_starts : at most this many starts are optimised (best initial error first); later ones
        only run while the fit so far looks poor (rms across the path > 5 % of the size).
    config : the thresholds of :attr:`FitResult.reliable
        <autocomplete3d.geometry.reliability.FitResult>` (``None``: the defaults).
    retime : passes that re-time the samples by their angle about the fitted axis (a pilot's
        speed wanders; 0: time alone places them).
    evidence : standard errors by which a climb must stand out of the pilot's wander to be
        kept (0: every climb and slope is kept).
    up : the world's up (3,), stored as a unit vector; ``None``: no tilt prior, no held cone
        slope, no known axis.
    max_points : long motions are thinned to about this many samples evenly spaced along the
        path: the geometry is as well constrained and each evaluation cheaper.
    tilt_prior_rad : one-sigma Gaussian prior (rad) on the axis's tilt from ``up`` (objects
        stand on the ground; over a partial turn a tilted axis and a climb look alike), its
        weight set against the pilot's wander; ``None`` (or ``up=None``) for no prior.
    cone_slope_prior : world ``dr/dz`` (m/m) a linear cone's slope is held at when the data
        do not show one (:data:`~autocomplete3d.geometry.priors.CONE_SLOPE_PRIOR`); 0 holds it
        at a cylinder's constant radius, as a test of cone against cylinder wants. Needs ``up``.
    cone_slope_evidence : standard errors by which a cone's slope must stand out to be kept
        instead of held at a non-zero ``cone_slope_prior``
        (:data:`~autocomplete3d.geometry.priors.CONE_SLOPE_EVIDENCE`); with a prior of 0 the
        slope takes the climb's test (``evidence``).
    axis_point, axis_point_sigma_m : a point (3,) m, world frame, on a known axis line along
        ``up`` (the circled object's, from a scene), and the one-sigma Gaussian prior (m) on the
        fitted axis line's offset from it, across ``up``, at the last sample's height (a pilot
        circles the object, so the orbit's axis passes through it); weighted against the
        pilot's wander like the tilt prior. Both or neither; needs ``up``.
    climb_prior_m_per_rad : one-sigma zero-mean Gaussian prior (m per rad) on a cylinder's
        or box's climb, weighted against the pilot's wander like the tilt prior: a soft
        alternative to the ``evidence`` test's hold, which shrinks a climb the wander leaves
        uncertain instead of dropping it; ``None`` for no prior (a cone's climb is never
        given one: a level cone orbit is a cylinder's motion).

    Vectors are stored as tuples of floats, so options compare and hash by value.
    """

    method: str = "lm"
    loss: str = "soft_l1"
    cone_model: str = DEFAULT_CONE_MODEL
    n_starts: int = 3
    config: ReliabilityConfig = field(default_factory=ReliabilityConfig)
    retime: int = 1
    evidence: float = 2.0
    up: tuple[float, float, float] | None = (0.0, 0.0, 1.0)
    max_points: int = 300
    tilt_prior_rad: float | None = TILT_PRIOR_RAD
    cone_slope_prior: float = CONE_SLOPE_PRIOR
    cone_slope_evidence: float = CONE_SLOPE_EVIDENCE
    axis_point: tuple[float, float, float] | None = None
    axis_point_sigma_m: float | None = None
    climb_prior_m_per_rad: float | None = None

    def __post_init__(self) -> None:
        def put(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        if self.method not in METHODS:
            raise ValueError(f"method must be 'trf', 'lm' or 'dogbox', got {self.method!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"unknown loss {self.loss!r}")
        if self.cone_model not in CONE_MODELS:
            raise ValueError(f"cone_model must be 'linear' or 'exponential', got {self.cone_model!r}")
        if _integer("n_starts", self.n_starts) < 1:
            raise ValueError(f"n_starts must be >= 1, got {self.n_starts!r}")
        put("n_starts", int(self.n_starts))
        cse = _real(self.cone_slope_evidence)
        if not (math.isfinite(cse) and cse >= 0):
            raise ValueError(f"cone_slope_evidence must be finite and >= 0, got {self.cone_slope_evidence!r}")
        put("cone_slope_evidence", cse)
        csp = _real(self.cone_slope_prior)
        if not (math.isfinite(csp) and abs(csp) <= MAX_CONE_SLOPE):
            raise ValueError(f"cone_slope_prior must be finite and within +-{MAX_CONE_SLOPE}, "
                             f"got {self.cone_slope_prior!r}")
        put("cone_slope_prior", csp)
        if self.config is None:
            put("config", ReliabilityConfig())
        elif not isinstance(self.config, ReliabilityConfig):
            raise ValueError(f"config must be a ReliabilityConfig or None, got {self.config!r}")
        if self.up is not None:
            up = _vector3(self.up)
            if up is None or not np.linalg.norm(up) > 0:
                raise ValueError(f"up must be a non-zero finite (3,) vector or None, got {self.up!r}")
            put("up", tuple(float(v) for v in up / np.linalg.norm(up)))
        if self.tilt_prior_rad is not None:
            tp = _real(self.tilt_prior_rad)
            if not (math.isfinite(tp) and tp > 0):
                raise ValueError(f"tilt_prior_rad must be a positive angle or None, got {self.tilt_prior_rad!r}")
            put("tilt_prior_rad", tp)
        if _integer("max_points", self.max_points) < MIN_POINTS:
            raise ValueError(f"max_points must be >= {MIN_POINTS}, got {self.max_points!r}")
        put("max_points", int(self.max_points))
        if (self.axis_point is None) != (self.axis_point_sigma_m is None):
            raise ValueError("axis_point and axis_point_sigma_m go together: give both or neither")
        if self.axis_point is not None:
            point = _vector3(self.axis_point)
            if point is None:
                raise ValueError(f"axis_point must be a finite (3,) point in m, got {self.axis_point!r}")
            if self.up is None:
                raise ValueError("axis_point needs up: the known axis line runs along it")
            sig = _real(self.axis_point_sigma_m)
            if not (math.isfinite(sig) and sig > 0):
                raise ValueError(f"axis_point_sigma_m must be a positive length in m, "
                                 f"got {self.axis_point_sigma_m!r}")
            put("axis_point", tuple(float(v) for v in point))
            put("axis_point_sigma_m", sig)
        if self.climb_prior_m_per_rad is not None:
            cp = _real(self.climb_prior_m_per_rad)
            if not (math.isfinite(cp) and cp > 0):
                raise ValueError(f"climb_prior_m_per_rad must be a positive climb (m per rad) or "
                                 f"None, got {self.climb_prior_m_per_rad!r}")
            put("climb_prior_m_per_rad", cp)
        if _integer("retime", self.retime) < 0:
            raise ValueError(f"retime must be >= 0, got {self.retime!r}")
        put("retime", int(self.retime))
        ev = _real(self.evidence)
        if not (math.isfinite(ev) and ev >= 0):
            raise ValueError(f"evidence must be finite and >= 0, got {self.evidence!r}")
        put("evidence", ev)

    @property
    def up_vector(self) -> np.ndarray | None:
        """``up`` (3,) as an array (unit), or ``None``."""
        return None if self.up is None else np.array(self.up)

    @property
    def tilt_sigma_rad(self) -> float | None:
        """The tilt prior's sigma (rad), ``None`` when there is none (also without ``up``)."""
        return None if self.up is None else self.tilt_prior_rad
