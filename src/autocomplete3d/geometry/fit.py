"""Least-squares fit of a partial motion (positions against time) to a placed helix.

The residual is the thesis's (eq. 3.3): model position at each sample time minus the measured
position, in 3D. Unlike the thesis the angular rate is fitted (a decision comes after about
half a turn, not exactly one), the orientation is any axis, and the start comes from
:mod:`autocomplete3d.geometry.init` (velocity-difference axis, Hyper circle fit, line fits),
with a few starts ranked by their initial error. The default solver is SciPy's
Levenberg-Marquardt (MINPACK, the thesis's choice; fastest here) with a ``soft_l1`` loss on
each sample's 3D distance, its scale the median distance after a first plain pass: it
discounts stretches where a pilot wandered off the orbit. The loss is applied by scaling each
residual vector (see :func:`_robust_problem`), so it works with ``lm`` too and the fit stays
rotation-equivariant. ``method="trf"`` (trust-region reflective, lsmr steps) is available.

Over a partial turn a tilted axis and a climb look alike, so the axis gets a Gaussian prior
on its tilt from ``up`` (``tilt_prior_rad``), weighted against the pilot's wander (and a box's
aspect a weak one, so a side not yet flown does not slide freely); a climb
(and a cone's taper) is kept only if it stands out of the posterior uncertainty, except a
cone's climb, which its class implies. When the circled object is known, ``axis_point`` puts
a Gaussian prior on the fitted axis line's offset from the object's (weighted likewise).
``reliable`` asks for enough arc, a residual small against the size and a completion that the parameter covariance pins down
(:func:`completion_spread`), with thresholds calibrated on simulated flights.

The parameter vector ``x`` is, in a frame ``R0`` fixed by the start: a rotation vector
perturbing ``R0`` (2 components; 3 for a box, whose yaw about the axis matters), the helix
origin in ``R0`` coordinates, phase, angular rate, then the shape parameters.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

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
FIT_TOL = 1e-6
#: Evaluations allowed to each start after the first (a probe for a better basin).
PROBE_NFEV = 8

def subsample_by_arc_length(positions: np.ndarray, max_points: int) -> np.ndarray:
    """Indices (k,) of at most ``max_points`` samples evenly spaced along the path (n, 3),
    first and last included; all indices when there are not more samples than that."""
    n = len(positions)
    if n <= max_points:
        return np.arange(n)
    seg = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    idx = np.searchsorted(cum, np.linspace(0.0, cum[-1], max_points))
    idx = np.unique(np.clip(idx, 0, n - 1))
    idx[0], idx[-1] = 0, n - 1
    return np.unique(idx)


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
    method, loss, cone_model = opts.method, opts.loss, opts.cone_model
    n_starts, config, retime, evidence = opts.n_starts, opts.config, opts.retime, opts.evidence
    up, max_points, tilt_prior_rad = opts.up_vector, opts.max_points, opts.tilt_prior_rad
    cone_slope_prior, cone_slope_evidence = opts.cone_slope_prior, opts.cone_slope_evidence
    axis_point = None if opts.axis_point is None else np.array(opts.axis_point)
    axis_point_sigma_m = opts.axis_point_sigma_m
    t_all, x_all = check_motion(t, positions)
    origin = x_all.mean(axis=0)
    # Long motions are thinned to ~max_points samples evenly spaced along the path: the
    # geometry is as well constrained and every residual evaluation is cheaper.
    keep = subsample_by_arc_length(x_all, int(max_points))
    t, x = t_all[keep], x_all[keep]
    xc = x - origin
    tau = t - t[-1]
    names = parameter_names(sh, cone_model)
    # trf's exact solver takes an SVD of the (3n, m) Jacobian every step, which multi-threaded
    # BLAS makes slow on a busy machine; lsmr needs only products with it.
    tr_solver = "lsmr" if method != "lm" else None
    tol = FIT_TOL  # cm accuracy on orbits of metres: tighter only costs evaluations

    def starts_for(axes: list[tuple[str, np.ndarray]], kind: Shape, point: np.ndarray | None = None
                   ) -> list[tuple[float, HelixModel, np.ndarray]]:
        """Starts (initial rms error, model, x0) of ``kind`` on these axes (through ``point``
        if given, in the centred frame), in the order of the axes and their guesses."""
        out = []
        for src, axis in axes:
            try:
                guesses = guess_for_axis(tau, xc, axis, kind, cone_model, src, point)
            except ValueError:
                continue
            for g in guesses:
                m = HelixModel(kind, cone_model, g, tau)
                x0 = m.x0(g)
                err = float(np.sqrt(np.mean(np.sum((m.positions(x0) - xc) ** 2, axis=1))))
                if math.isfinite(err):
                    out.append((err, m, x0))
        return out

    starts = sorted(starts_for(axis_candidates(tau, xc), sh), key=lambda e: e[0])  # best first
    if axis_point is not None:  # the known axis line's start first: the prior's optimum is near it
        starts = starts_for([("known", up)], sh, axis_point - origin) + starts
    if not starts:
        raise ValueError("no usable initial guess: the positions do not turn about any axis")

    best = None
    nfev = 0
    f_scale = None
    kw = dict(method=method, x_scale="jac", tr_solver=tr_solver, ftol=tol, xtol=tol, gtol=tol)

    robust: bool | None = None  # decided once, on the first plain pass

    point_c = None if axis_point is None else axis_point - origin
    weights = initial_weights([e[0] for e in starts], size_of(sh, starts[0][2], starts[0][1].nrot),
                              sh is Shape.BOX, axis_point_sigma_m)

    def extras(m: HelixModel, fun, jac, hold, nx):
        return with_rows(fun, jac, prior_rows(m, weights, up, point_c, nx, hold, hold_at))

    def solve(m: HelixModel, x0: np.ndarray, hold: dict[int, float] | None = None,
              max_nfev: int | None = None):
        nonlocal f_scale, robust
        fun, jac = (lambda p: (m.positions(p) - xc).ravel()), m.jac
        fun, jac = extras(m, fun, jac, hold, len(x0))
        r = least_squares(fun, x0, jac=jac, max_nfev=max_nfev, **kw)
        ne = r.nfev
        if robust is None and loss != "linear":
            # The robust pass only pays when some samples lie far out of the rest's spread.
            d = np.linalg.norm(r.fun[: 3 * len(xc)].reshape(-1, 3), axis=1)
            robust = bool(np.percentile(d, 99) > OUTLIER_RATIO * np.median(d))
        if robust:
            if f_scale is None:  # one scale for every start, so their costs compare
                d = np.linalg.norm(r.fun[: 3 * len(xc)].reshape(-1, 3), axis=1)
                f_scale = max(float(np.median(d)), 1e-6 * (1.0 + float(np.ptp(xc))))
            fun, jac = robust_residuals(m, xc, loss, f_scale)
            fun, jac = extras(m, fun, jac, hold, len(x0))
            r = least_squares(fun, r.x, jac=jac, max_nfev=max_nfev, **kw)
            ne += r.nfev
        return r, ne

    hold_at: dict[int, float] = {}  # where held parameters are held (0 if not listed)
    solved: list[tuple[np.ndarray, np.ndarray, float]] = []  # frame, origin, size of each fit
    tried = 0
    for _, m, x0 in starts:
        if tried >= int(n_starts):
            break
        if any(_same_basin(m, x0, *sol) for sol in solved):
            continue  # a start next to a solved fit's answer would only find it again
        # Later starts are probes with a budget: they only have to show a better basin (the
        # best is refined to convergence by the re-timed solve).
        r, ne = solve(m, x0, max_nfev=None if tried == 0 else PROBE_NFEV)
        tried += 1
        nfev += ne
        cost = float(r.fun @ r.fun)
        if best is None or cost < best[0]:
            best = (cost, m, r)
        rot, tr = m.frame(r.x)
        solved.append((rot, tr, size_of(sh, r.x, m.nrot)))
        # Good enough to stop: across the path (re-timing removes the along-track part).
        pts = best[1].positions(best[2].x)
        e = pts - xc
        tan = np.gradient(pts, axis=0)
        tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
        e -= np.sum(e * tan, axis=1, keepdims=True) * tan
        size = size_of(sh, best[2].x, best[1].nrot)
        if math.sqrt(float(np.sum(e * e)) / len(t)) < 0.05 * max(size, 1e-9) and best[2].success:
            break
    _, m, r = best
    n3 = 3 * len(xc)
    # Posterior weights of the priors: the data's cost counts each correlated stretch of the
    # pilot's wander once.
    weights = posterior_weights(weights, wander_sigma(r.fun[:n3].reshape(-1, 3), len(r.x)),
                                size_of(sh, r.x, m.nrot),
                                tilt_prior_rad if up is not None else None, axis_point_sigma_m)
    if int(retime) < 1 and (weights.tilt > 0 or weights.centre > 0 or not r.success):  # priors, or a probe's budget
        r, ne = solve(m, r.x)
        nfev += ne
    for _ in range(int(retime)):  # sample parameters from the geometry, not the clock
        m = m.with_tau(m.retimed(r.x, xc))
        r, ne = solve(m, r.x)
        nfev += ne
    held: tuple[str, ...] = ()
    res = corr = None
    if evidence > 0:
        # Drift mistaken for a climb or a taper: keep the pitch (and a cone's slope) only if
        # it stands out of the pilot's wander, judged with the residuals' correlation length.
        res = m.positions(r.x) - xc
        corr = correlation_length(res)
        # Posterior std: the Jacobian's rows include the tilt prior's, which tell a climb from
        # a tilted axis (alike over a partial turn: a level orbit would look like a climb).
        std = param_std_from_jacobian(r.jac, r.fun[:n3], names)
        hold, at, held = unseen_parameters(m, r.x, float(r.fun @ r.fun), names, std, corr, up,
                                           evidence, cone_slope_prior, cone_slope_evidence)
        hold_at.update(at)
        if hold:
            x1 = r.x.copy()
            x1[list(hold)] = [hold_at.get(j, 0.0) for j in hold]
            r, ne = solve(m, x1, hold)
            nfev += ne
            r.x[list(hold)] = [hold_at.get(j, 0.0) for j in hold]
    params = params_from_x(m, r.x, origin, float(t[-1]))
    xc_all = x_all - origin
    m_all = m.with_tau(t_all - t_all[-1])
    if int(retime) > 0:
        m_all = m_all.with_tau(m_all.retimed(r.x, xc_all))
    resid = (m_all.positions(r.x) - xc_all).ravel()
    # Data rows and the priors' (the aspect's, the tilt's 3, then the centre's last 3); held
    # parameters are fixed (their penalty rows come first after the data's).
    n_prior = weights.n_rows
    jac_post = np.vstack([r.jac[:n3], r.jac[len(r.fun) - n_prior:]]) if n_prior else r.jac[:n3]
    res_w = r.fun[:n3].reshape(-1, 3)  # the solver's (weighted) residuals
    if res is None or not np.array_equal(res_w, res):  # else the evidence test's, unchanged
        corr = correlation_length(res_w)
    spread = completion_spread(m, r.x, jac_post, r.fun[:n3], corr, params.size_m,
                               fixed=tuple(names.index(h) for h in held))
    return finish(sh, params, r.x, resid, r.jac[:n3], x_all, r.cost, r.success, r.message, nfev,
                  names, method, loss, config, fun_w=r.fun[:n3], completion_std_rel=spread)


def fit_helix_thesis(t: np.ndarray, positions: np.ndarray, shape: Shape | str) -> FitResult:
    """The thesis's plain method (see :mod:`autocomplete3d.geometry.thesis`): the baseline."""
    return fit_thesis(t, positions, shape)
