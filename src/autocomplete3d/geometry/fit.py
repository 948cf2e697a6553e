"""Least-squares fit of a partial motion (positions against time) to a placed helix.

The residual is the thesis's (eq. 3.3): model position at each sample time minus the measured
position, in 3D. Unlike the thesis the angular rate is fitted (a decision comes after about
half a turn, not exactly one), the orientation is any axis, and the start comes from
:mod:`autocomplete3d.geometry.init` (velocity-difference axis, Hyper circle fit, line fits),
with a few starts ranked by their initial error. The default solver is SciPy's
Levenberg-Marquardt (MINPACK, the thesis's choice; fastest here) with a ``soft_l1`` loss on
each sample's 3D distance, its scale the median distance after a first plain pass: it
discounts stretches where a pilot wandered off the orbit. ``method="trf"`` (trust-region
reflective, lsmr steps) is available.

:func:`fit_helix` runs in stages, each a function here: :func:`_prepare` (check and thin the
motion), :func:`_starts` (initial guesses ranked by their error), :func:`_search` (solve the
best few with the priors' first weights; the first plain solve decides whether a robust pass
pays), the priors' posterior weights, :func:`_refine` (solves re-timed by the samples'
angles), :func:`_hold_unseen` (hold a climb or a cone slope the data do not show) and
:func:`_result` (residuals of every sample, the completion's spread, the assessment).
The parts live beside it: :mod:`~autocomplete3d.geometry.options` (what a fit is given),
:mod:`~autocomplete3d.geometry.model` (positions and Jacobian of each helix kind),
:mod:`~autocomplete3d.geometry.priors` and :mod:`~autocomplete3d.geometry.reliability`
(:class:`FitResult`, whether to trust it); every name is importable from here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from autocomplete3d.geometry.arc import subsample_by_arc_length, unit_tangents
from autocomplete3d.geometry.init import (  # noqa: F401 (box_u_from_angle: see _local below)
    axis_candidates,
    box_u_from_angle,
    guess_for_axis,
)
from autocomplete3d.geometry.model import (
    HelixModel,
    local_jacobian,
    local_points,
    parameter_names,
    params_from_x,
    robust_residuals,
    size_of,
)
from autocomplete3d.geometry.options import (
    DEFAULT_CONE_MODEL,
    MAX_ABS_COORD_M,
    MIN_POINTS,
    FitOptions,
    check_motion,
)
from autocomplete3d.geometry.priors import (
    ASPECT_PRIOR_REL,
    CONE_SLOPE_EVIDENCE,
    CONE_SLOPE_PRIOR,
    KNOWN_AXIS_PRIOR_RAD,
    KNOWN_CENTRE_PRIOR_M,
    MAX_CONE_SLOPE,
    TILT_PRIOR_RAD,
    PriorWeights,
    initial_weights,
    posterior_weights,
    prior_rows,
    unseen_parameters,
    wander_sigma,
    with_rows,
)
from autocomplete3d.geometry.reliability import (
    FitResult,
    ReliabilityConfig,
    assess,
    completion_spread,
    completion_spread_with_profile,
    correlation_length,
    finish,
    param_std_from_jacobian,
)
from autocomplete3d.geometry.thesis import fit_thesis
from autocomplete3d.types import Shape, parse_shape

__all__ = [
    "ASPECT_PRIOR_REL",
    "CONE_SLOPE_EVIDENCE",
    "CONE_SLOPE_PRIOR",
    "DEFAULT_CONE_MODEL",
    "FIT_TOL",
    "KNOWN_AXIS_PRIOR_RAD",
    "KNOWN_CENTRE_PRIOR_M",
    "MAX_ABS_COORD_M",
    "MAX_CONE_SLOPE",
    "MIN_POINTS",
    "OUTLIER_RATIO",
    "PROBE_NFEV",
    "TILT_PRIOR_RAD",
    "FitOptions",
    "FitResult",
    "ReliabilityConfig",
    "assess",
    "check_motion",
    "completion_spread",
    "correlation_length",
    "finish",
    "fit_helix",
    "fit_helix_thesis",
    "param_std_from_jacobian",
    "parameter_names",
    "subsample_by_arc_length",
]
# benchmarks/bench_fit.py reads (and swaps) these, and box_u_from_angle, under these names.
_local, _local_jac = local_points, local_jacobian

#: A robust pass runs when the 99th percentile sample distance exceeds this many medians.
OUTLIER_RATIO = 3.5
#: Solver tolerance (ftol, xtol, gtol): cm accuracy on orbits of metres; tighter only costs
#: evaluations.
FIT_TOL = 1e-6
#: Evaluations allowed to each start after the first (a probe for a better basin).
PROBE_NFEV = 8
#: A start's fit is good enough to stop at when its rms across the path is under this
#: fraction of the size.
GOOD_ACROSS_REL = 0.05


# -- the stages' values ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Motion:
    """The motion as fitted: every sample (``t_all`` s, ``x_all`` m), and the thinned ones
    (``t``; ``xc`` centred on ``origin``, the mean of all; ``tau`` s, 0 at the last)."""

    t_all: np.ndarray
    x_all: np.ndarray
    origin: np.ndarray
    t: np.ndarray
    xc: np.ndarray
    tau: np.ndarray


class _Start(NamedTuple):
    """A start: its initial rms error (m), its model and parameter vector."""

    err: float
    model: HelixModel
    x0: np.ndarray


@dataclass(frozen=True, eq=False)
class _Problem:
    """What every solve of one fit shares: the centred samples (n, 3), the loss, ``up`` and
    the known axis point (centred frame) of the priors, and the solver's settings."""

    xc: np.ndarray
    loss: str
    up: np.ndarray | None
    point_c: np.ndarray | None
    solver: dict


@dataclass(frozen=True)
class _Robust:
    """The robust pass, decided on the first plain solve: its loss scale (m), or ``None`` for
    no robust pass. One scale for every start, so their costs compare."""

    f_scale: float | None


# -- the stages ---------------------------------------------------------------------------------
def _prepare(t: np.ndarray, positions: np.ndarray, max_points: int) -> _Motion:
    """Check the motion; thin it to about ``max_points`` samples evenly spaced along the path
    (the geometry is as well constrained and every evaluation cheaper)."""
    t_all, x_all = check_motion(t, positions)
    origin = x_all.mean(axis=0)
    keep = subsample_by_arc_length(x_all, max_points)
    t, x = t_all[keep], x_all[keep]
    return _Motion(t_all=t_all, x_all=x_all, origin=origin, t=t, xc=x - origin, tau=t - t[-1])


def _starts_on(motion: _Motion, axes: list[tuple[str, np.ndarray]], shape: Shape,
               cone_model: str, point: np.ndarray | None = None) -> list[_Start]:
    """Starts of ``shape`` on these axes (through ``point`` if given, in the centred frame),
    in the order of the axes and their guesses; an axis without a guess gives none."""
    out = []
    for src, axis in axes:
        try:
            guesses = guess_for_axis(motion.tau, motion.xc, axis, shape, cone_model, src, point)
        except ValueError:
            continue
        for g in guesses:
            m = HelixModel(shape, cone_model, g, motion.tau)
            x0 = m.x0(g)
            err = float(np.sqrt(np.mean(np.sum((m.positions(x0) - motion.xc) ** 2, axis=1))))
            if math.isfinite(err):
                out.append(_Start(err, m, x0))
    return out


def _starts(motion: _Motion, shape: Shape, cone_model: str, up: np.ndarray | None,
            point_c: np.ndarray | None) -> list[_Start]:
    """The starts, best initial error first; the known axis line's (``point_c``, along
    ``up``) before them all: the prior's optimum is near it."""
    starts = sorted(_starts_on(motion, axis_candidates(motion.tau, motion.xc), shape, cone_model),
                    key=lambda e: e.err)
    if point_c is not None:
        starts = _starts_on(motion, [("known", up)], shape, cone_model, point_c) + starts
    if not starts:
        raise ValueError("no usable initial guess: the positions do not turn about any axis")
    return starts


def _robustness(problem: _Problem, r: OptimizeResult) -> _Robust:
    """Whether a robust pass pays (some samples lie far out of the rest's spread, after the
    plain solve ``r``) and its scale: the median sample distance."""
    if problem.loss == "linear":
        return _Robust(None)
    d = np.linalg.norm(r.fun[: 3 * len(problem.xc)].reshape(-1, 3), axis=1)
    if not np.percentile(d, 99) > OUTLIER_RATIO * np.median(d):
        return _Robust(None)
    return _Robust(max(float(np.median(d)), 1e-6 * (1.0 + float(np.ptp(problem.xc)))))


def _solve(problem: _Problem, m: HelixModel, x0: np.ndarray, weights: PriorWeights,
           robust: _Robust | None, hold: dict[int, float] | None = None,
           hold_at: dict[int, float] | None = None, max_nfev: int | None = None
           ) -> tuple[OptimizeResult, int, _Robust]:
    """One solve from ``x0`` with the priors' rows (and ``hold``'s): plain, then robust if
    ``robust`` says so (``None``: decide it on this solve). Returns the result, the
    evaluations used and the robustness decided."""
    xc = problem.xc
    rows = prior_rows(m, weights, problem.up, problem.point_c, len(x0), hold, hold_at)
    fun, jac = with_rows(lambda p: (m.positions(p) - xc).ravel(), m.jac, rows)
    r = least_squares(fun, x0, jac=jac, max_nfev=max_nfev, **problem.solver)
    ne = r.nfev
    if robust is None:
        robust = _robustness(problem, r)
    if robust.f_scale is not None:
        fun, jac = with_rows(*robust_residuals(m, xc, problem.loss, robust.f_scale), rows)
        r = least_squares(fun, r.x, jac=jac, max_nfev=max_nfev, **problem.solver)
        ne += r.nfev
    return r, ne, robust


def _good_enough(problem: _Problem, shape: Shape, m: HelixModel, r: OptimizeResult) -> bool:
    """Whether fit ``r`` converged with an rms across the path (re-timing removes the
    along-track part) under :data:`GOOD_ACROSS_REL` of its size."""
    pts = m.positions(r.x)
    e = pts - problem.xc
    tan = unit_tangents(pts)
    e -= np.sum(e * tan, axis=1, keepdims=True) * tan
    size = size_of(shape, r.x, m.nrot)
    return bool(math.sqrt(float(np.sum(e * e)) / len(problem.xc))
                < GOOD_ACROSS_REL * max(size, 1e-9) and r.success)


def _same_basin(m: HelixModel, x0: np.ndarray, rot: np.ndarray, origin: np.ndarray, size: float) -> bool:
    """Whether start ``x0`` of ``m`` is next to a fitted answer (frame ``rot``, helix origin
    ``origin``, ``size``): axis within 5 deg, axis line within 10 % of the size and, for a
    box, sides within 10 deg (modulo a quarter turn)."""
    r0, t0 = m.frame(x0)
    if abs(float(r0[:, 2] @ rot[:, 2])) < math.cos(math.radians(5.0)):
        return False
    d = t0 - origin
    if np.linalg.norm(d - (d @ rot[:, 2]) * rot[:, 2]) > 0.1 * max(size, 1e-9):
        return False
    if m.shape is Shape.BOX:
        yaw = math.atan2(float(r0[:, 0] @ rot[:, 1]), float(r0[:, 0] @ rot[:, 0]))
        if abs(math.remainder(yaw, 0.5 * math.pi)) > math.radians(10.0):
            return False
    return True


# -- the fitter ---------------------------------------------------------------------------------
def _search(problem: _Problem, shape: Shape, starts: list[_Start], n_starts: int,
            weights: PriorWeights) -> tuple[HelixModel, OptimizeResult, int, _Robust]:
    """Solve up to ``n_starts`` starts, best first, and keep the lowest cost; a start next to
    a solved fit's answer is skipped (it would only find it again), and the search stops
    once a fit is good enough. Later starts are probes with a budget (:data:`PROBE_NFEV`):
    they only have to show a better basin, which the next stage refines."""
    best: tuple[float, HelixModel, OptimizeResult] | None = None
    nfev, tried = 0, 0
    robust: _Robust | None = None
    solved: list[tuple[np.ndarray, np.ndarray, float]] = []  # frame, origin, size of each fit
    for start in starts:
        if tried >= n_starts:
            break
        m, x0 = start.model, start.x0
        if any(_same_basin(m, x0, *sol) for sol in solved):
            continue
        r, ne, robust = _solve(problem, m, x0, weights, robust,
                               max_nfev=None if tried == 0 else PROBE_NFEV)
        tried += 1
        nfev += ne
        cost = float(r.fun @ r.fun)
        if best is None or cost < best[0]:
            best = (cost, m, r)
        rot, tr = m.frame(r.x)
        solved.append((rot, tr, size_of(shape, r.x, m.nrot)))
        if _good_enough(problem, shape, best[1], best[2]):
            break
    assert best is not None and robust is not None  # the first start is always solved
    return best[1], best[2], nfev, robust


def _refine(problem: _Problem, m: HelixModel, r: OptimizeResult, weights: PriorWeights,
            robust: _Robust, retime: int) -> tuple[HelixModel, OptimizeResult, int]:
    """Solve again with the posterior weights: ``retime`` times with sample parameters from
    the geometry, not the clock (:meth:`HelixModel.retimed`), or once without re-timing if
    a prior is on or the search stopped on a probe's budget."""
    nfev = 0
    if retime < 1 and (weights.tilt > 0 or weights.centre > 0 or weights.climb > 0
                       or not r.success):
        r, ne, _ = _solve(problem, m, r.x, weights, robust)
        nfev += ne
    for _ in range(retime):
        m = m.with_tau(m.retimed(r.x, problem.xc))
        r, ne, _ = _solve(problem, m, r.x, weights, robust)
        nfev += ne
    return m, r, nfev


def _hold_unseen(problem: _Problem, m: HelixModel, r: OptimizeResult, weights: PriorWeights,
                 robust: _Robust, names: tuple[str, ...], opts: FitOptions
                 ) -> tuple[OptimizeResult, int, tuple[str, ...]]:
    """Drift mistaken for a climb or a taper: hold what does not stand out of the pilot's
    wander (:func:`~autocomplete3d.geometry.priors.unseen_parameters`) and solve again.
    Returns the result, the evaluations used and the names held."""
    if not opts.evidence > 0:
        return r, 0, ()
    n3 = 3 * len(problem.xc)
    corr = correlation_length(m.positions(r.x) - problem.xc)
    # Posterior std: the Jacobian's rows include the tilt prior's, which tell a climb from
    # a tilted axis (alike over a partial turn: a level orbit would look like a climb).
    std = param_std_from_jacobian(r.jac, r.fun[:n3], names)
    hold, hold_at, held = unseen_parameters(m, r.x, float(r.fun @ r.fun), names, std, corr,
                                            problem.up, opts.evidence, opts.cone_slope_prior,
                                            opts.cone_slope_evidence)
    if not hold:
        return r, 0, held
    x1 = r.x.copy()
    x1[list(hold)] = [hold_at.get(j, 0.0) for j in hold]
    r, ne, _ = _solve(problem, m, x1, weights, robust, hold, hold_at)
    r.x[list(hold)] = [hold_at.get(j, 0.0) for j in hold]
    return r, ne, held


def _result(motion: _Motion, shape: Shape, m: HelixModel, r: OptimizeResult,
            weights: PriorWeights, names: tuple[str, ...], held: tuple[str, ...], nfev: int,
            opts: FitOptions) -> FitResult:
    """The :class:`FitResult`: residuals of every sample (re-timed like the fit), the
    completion's spread from the data's and the priors' Jacobian rows (held parameters
    fixed), and the assessment."""
    params = params_from_x(m, r.x, motion.origin, float(motion.t[-1]))
    xc_all = motion.x_all - motion.origin
    m_all = m.with_tau(motion.t_all - motion.t_all[-1])
    if opts.retime > 0:
        m_all = m_all.with_tau(m_all.retimed(r.x, xc_all))
    resid = (m_all.positions(r.x) - xc_all).ravel()
    n3 = 3 * len(motion.xc)
    # Data rows and the priors' (the aspect's, the tilt's 3, the centre's 3, the climb's); held
    # parameters' penalty rows come between them and are left out: those are fixed.
    n_prior = weights.n_rows
    jac_post = np.vstack([r.jac[:n3], r.jac[len(r.fun) - n_prior:]]) if n_prior else r.jac[:n3]
    corr = correlation_length(r.fun[:n3].reshape(-1, 3))  # of the solver's (weighted) residuals
    spread, profile = completion_spread_with_profile(m, r.x, jac_post, r.fun[:n3], corr,
                                                     params.size_m,
                                                     fixed=tuple(names.index(h) for h in held))
    return finish(shape, params, r.x, resid, r.jac[:n3], motion.x_all, r.cost, r.success,
                  r.message, nfev, names, opts.method, opts.loss, opts.config,
                  fun_w=r.fun[:n3], completion_std_rel=spread,
                  completion_std_profile_rel=profile)


# -- the fitter ---------------------------------------------------------------------------------
def fit_helix(t: np.ndarray, positions: np.ndarray, shape: Shape | str, *,
              options: FitOptions | None = None, **keywords) -> FitResult:
    """Fit a partial motion to a placed helix of kind ``shape``.

    Parameters
    ----------
    t : (n,) s, strictly increasing.  positions : (n, 3) m, world frame.
    shape : ``"cylinder"``, ``"cone"`` or ``"box"``.
    options : how to fit (:class:`~autocomplete3d.geometry.options.FitOptions`; its defaults
        if ``None``).
    **keywords : fields of :class:`~autocomplete3d.geometry.options.FitOptions`, overriding
        those of ``options`` (``fit_helix(t, x, "cone", loss="linear")``).
    """
    sh = parse_shape(shape)
    if options is None:
        opts = FitOptions(**keywords)
    else:
        opts = replace(options, **keywords) if keywords else options
    motion = _prepare(t, positions, opts.max_points)
    up = opts.up_vector
    point_c = None if opts.axis_point is None else np.array(opts.axis_point) - motion.origin
    names = parameter_names(sh, opts.cone_model)
    starts = _starts(motion, sh, opts.cone_model, up, point_c)
    # trf's exact solver takes an SVD of the (3n, m) Jacobian every step, which multi-threaded
    # BLAS makes slow on a busy machine; lsmr needs only products with it.
    solver = dict(method=opts.method, x_scale="jac", tr_solver="lsmr" if opts.method != "lm" else None,
                  ftol=FIT_TOL, xtol=FIT_TOL, gtol=FIT_TOL)
    problem = _Problem(xc=motion.xc, loss=opts.loss, up=up, point_c=point_c, solver=solver)
    first = starts[0]
    weights = initial_weights([s.err for s in starts], size_of(sh, first.x0, first.model.nrot),
                              sh is Shape.BOX, opts.axis_point_sigma_m)
    m, r, nfev, robust = _search(problem, sh, starts, opts.n_starts, weights)
    # The priors against the pilot's wander: each correlated stretch of it counts once.
    n3 = 3 * len(motion.xc)
    weights = posterior_weights(weights, wander_sigma(r.fun[:n3].reshape(-1, 3), len(r.x)),
                                size_of(sh, r.x, m.nrot), opts.tilt_sigma_rad,
                                opts.axis_point_sigma_m,
                                None if sh is Shape.CONE else opts.climb_prior_m_per_rad)
    m, r, ne = _refine(problem, m, r, weights, robust, opts.retime)
    nfev += ne
    r, ne, held = _hold_unseen(problem, m, r, weights, robust, names, opts)
    nfev += ne
    return _result(motion, sh, m, r, weights, names, held, nfev, opts)


def fit_helix_thesis(t: np.ndarray, positions: np.ndarray, shape: Shape | str) -> FitResult:
    """The thesis's plain method (see :mod:`autocomplete3d.geometry.thesis`): the baseline."""
    return fit_thesis(t, positions, shape)
