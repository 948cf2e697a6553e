"""How far a helix fit can be trusted, and the result that says so.

:class:`FitResult` carries a fit with its uncertainty: parameter standard errors from the
Jacobian, the residuals' correlation length (a pilot's wander is not white noise, so the
standard errors are widened by it) and the spread of the completion the parameter
covariance implies (:func:`completion_spread`). :func:`assess` turns these into the reasons,
if any, not to offer the fit, against the thresholds of :class:`ReliabilityConfig`.
Shared by the fitter (:mod:`autocomplete3d.geometry.fit`) and the thesis baseline
(:mod:`autocomplete3d.geometry.thesis`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from autocomplete3d.geometry.arc import unit_tangents
from autocomplete3d.geometry.helices import TWO_PI, HelixParams
from autocomplete3d.types import Shape

if TYPE_CHECKING:
    from autocomplete3d.geometry.model import HelixModel

__all__ = [
    "FitResult",
    "ReliabilityConfig",
    "assess",
    "completion_spread",
    "completion_spread_with_profile",
    "spread_over",
    "correlation_length",
    "finish",
    "param_std_from_jacobian",
    "rest_of_orbit_rev",
    "wander_gate_reasons",
]


@dataclass(frozen=True)
class ReliabilityConfig:
    """Thresholds of :attr:`FitResult.reliable` (SI units).

    ``max_completion_std_rel`` (spread of the completion from the parameter covariance, see
    :func:`completion_spread`) and ``max_rmse_ratio`` (rms residual over the size: the
    pilot's wander, which the fit cannot tell from the orbit) are calibrated together on
    simulated flights cut after 200-300 deg (``benchmarks/bench_fit.py``): of the pairs on a
    grid whose reliable flights exceed a completion error of 0.25 at most 2 % of the time (a
    margin for other pilots), the one keeping most good fits reliable.

    ``wander_gate`` (off by default) adds a second route for a pilot who weaves far more than
    ``max_rmse_ratio`` allows: the completion is offered when it is expected to stray from the
    orbit less than the pilot does (:func:`wander_gate_reasons`): the fit converged, pins the
    size and axis as above, has covered at least ``wander_min_arc_rad`` of the orbit, its
    residual is under ``wander_max_rmse_ratio`` of the size, and the completion's spread over
    what is left of an orbit of ``orbit_rev`` revolutions (at most one, at least a fifth) is at
    most ``wander_spread_ratio`` times the pilot's own wander (the rms residual over the size).
    Chosen with ``benchmarks/bench_weaving.py`` on intermittent simulated pilots.
    """

    min_arc_rad: float = math.radians(120.0)
    max_rmse_ratio: float = 0.05
    max_size_rel_std: float = 0.25
    max_axis_std_rad: float = math.radians(15.0)
    max_completion_std_rel: float = 0.08
    min_size_m: float = 0.3
    max_size_m: float = 100.0
    wander_gate: bool = False
    wander_min_arc_rad: float = math.radians(220.0)
    wander_max_rmse_ratio: float = 0.3
    wander_spread_ratio: float = 0.75
    orbit_rev: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.wander_gate, bool | np.bool_):
            raise ValueError(f"wander_gate must be True or False, got {self.wander_gate!r}")
        object.__setattr__(self, "wander_gate", bool(self.wander_gate))
        for name in self.__dataclass_fields__:
            if name == "wander_gate":
                continue
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if self.min_size_m >= self.max_size_m:
            raise ValueError(f"min_size_m ({self.min_size_m}) must be < max_size_m ({self.max_size_m})")


@dataclass(frozen=True, eq=False)
class FitResult:
    """Outcome of a helix fit (SciPy ``OptimizeResult`` names).

    ``rmse`` is the root mean square 3D distance (m) between samples and model positions;
    ``residual_m`` (n,) those distances; ``arc_rad`` the angle the data cover about the fitted
    axis; ``param_std`` one-sigma uncertainties from the Jacobian, ``(J^T J)^-1 sigma^2``, keyed
    by :func:`~autocomplete3d.geometry.fit.parameter_names` plus derived ``axis_rad`` (tilt of the axis) and ``size_rel``.
    ``reason`` is ``""`` when ``reliable``, otherwise sentences saying why not.
    ``completion_std_rel`` is the one-sigma spread, across the path and over the fitted size,
    of the next revolution implied by the parameter covariance (:func:`completion_spread`):
    how far the completion may stray because the partial motion leaves the orbit uncertain.
    ``completion_std_profile_rel`` (48,) is that spread at travelled angles evenly spaced over
    the revolution (``None`` if not computed): :meth:`completion_std_rel_over` reads it.
    """

    params: HelixParams
    x: np.ndarray
    cost: float
    rmse: float
    success: bool
    message: str
    nfev: int
    param_std: dict[str, float]
    reliable: bool
    reason: str
    arc_rad: float
    residual_m: np.ndarray
    method: str
    loss: str
    completion_std_rel: float = math.nan
    completion_std_profile_rel: np.ndarray | None = None

    def completion_std_rel_over(self, revolutions: float) -> float:
        """The completion's one-sigma spread (over the size) over its first ``revolutions``
        (at most 1; a shorter completion strays less); ``completion_std_rel`` for 1, NaN
        without a profile."""
        if self.completion_std_profile_rel is None:
            return math.nan if revolutions < 1 else self.completion_std_rel
        if revolutions >= 1:
            return self.completion_std_rel
        return spread_over(self.completion_std_profile_rel, revolutions)


def param_std_from_jacobian(jac: np.ndarray, fun: np.ndarray, names: tuple[str, ...]) -> dict[str, float]:
    """One-sigma parameter std ``sqrt(diag((J^T J)^+ sigma^2))``, sigma^2 = |fun|^2 / (m - n)."""
    m, n = jac.shape
    dof = max(m - n, 1)
    sigma2 = float(fun @ fun) / dof
    # Eigen-decomposition of the small (n, n) normal matrix: cheaper than an SVD of J.
    lam, vec = np.linalg.eigh(jac.T @ jac)
    tol = max(float(lam[-1]), 0.0) * max(m, n) * 1e-12
    inv = np.where(lam > tol, 1.0 / np.maximum(lam, tol), 0.0)  # pseudo-inverse
    with np.errstate(invalid="ignore"):
        var = np.nan_to_num((vec**2) @ inv, nan=np.inf) * sigma2
    with np.errstate(invalid="ignore"):
        std = np.sqrt(np.where(np.isfinite(var), var, np.inf))
    return {name: float(v) for name, v in zip(names, std, strict=True)}


def _data_arc(params: HelixParams, positions: np.ndarray) -> float:
    q = (positions - params.translation) @ params.rotation
    return float(abs(np.unwrap(np.arctan2(q[:, 1], q[:, 0]))[[0, -1]] @ [-1, 1]))


def wander_gate_reasons(params: HelixParams, rmse: float, arc_rad: float,
                        std: dict[str, float], success: bool, config: ReliabilityConfig,
                        completion_std_rel_rest: float) -> list[str]:
    """Reasons (none: offer) why the completion of a weaving pilot's fit is not expected to
    stray less than the pilot: the route of ``config.wander_gate`` (see
    :class:`ReliabilityConfig`). ``completion_std_rel_rest`` is the completion's one-sigma
    spread over the size across the rest of the orbit (:meth:`FitResult.completion_std_rel_over`)."""
    reasons = []
    size = params.size_m
    wander = rmse / size if size > 0 else math.inf
    if not success:
        reasons.append("the least-squares solver did not converge")
    if arc_rad < config.wander_min_arc_rad:
        reasons.append(f"a weaving pilot's orbit is pinned only after "
                       f"{math.degrees(config.wander_min_arc_rad):.0f} deg "
                       f"(flown {math.degrees(arc_rad):.0f})")
    if not wander <= config.wander_max_rmse_ratio:
        reasons.append(f"the pilot weaves {100 * wander:.0f}% of the size about the fit "
                       f"(allowed {100 * config.wander_max_rmse_ratio:.0f}%)")
    if not config.min_size_m <= size <= config.max_size_m:
        reasons.append(f"the fitted size {size:.2f} m is implausible")
    if std.get("size_rel", 0.0) > config.max_size_rel_std:
        reasons.append(f"the fitted size is uncertain ({100 * std['size_rel']:.0f}% std)")
    if std.get("axis_rad", 0.0) > config.max_axis_std_rad:
        reasons.append(f"the fitted axis is uncertain ({math.degrees(std['axis_rad']):.0f} deg std)")
    if not completion_std_rel_rest <= config.wander_spread_ratio * wander:
        reasons.append(f"the completion may stray {100 * completion_std_rel_rest:.0f}% of the "
                       f"size, more than {config.wander_spread_ratio:g} of the pilot's own "
                       f"wander ({100 * wander:.0f}%)")
    return reasons


def rest_of_orbit_rev(arc_rad: float, config: ReliabilityConfig) -> float:
    """What is left (revolutions, between a fifth and one) of an orbit of ``config.orbit_rev``
    revolutions after ``arc_rad`` of it."""
    return min(max(config.orbit_rev - arc_rad / TWO_PI, 0.2), 1.0)


def assess(params: HelixParams, rmse: float, arc_rad: float, std: dict[str, float],
           success: bool, config: ReliabilityConfig, completion_std_rel: float = math.nan,
           completion_std_profile_rel: np.ndarray | None = None) -> str:
    """Reasons (``""`` if none) why a fit should not be trusted: those of the fixed thresholds
    unless ``config.wander_gate`` offers it by the pilot's own wander (then the reasons of
    both routes)."""
    reasons = _threshold_reasons(params, rmse, arc_rad, std, success, config, completion_std_rel)
    if not reasons or not config.wander_gate:
        return "; ".join(reasons)
    rest = rest_of_orbit_rev(arc_rad, config)
    if completion_std_profile_rel is None:
        spread_rest = completion_std_rel
    else:
        spread_rest = spread_over(completion_std_profile_rel, rest)
    if not math.isfinite(spread_rest):
        spread_rest = math.inf
    wander = wander_gate_reasons(params, rmse, arc_rad, std, success, config, spread_rest)
    if not wander:
        return ""
    return "; ".join(reasons) + "; nor for a weaving pilot: " + "; ".join(wander)


def _threshold_reasons(params: HelixParams, rmse: float, arc_rad: float, std: dict[str, float],
                       success: bool, config: ReliabilityConfig,
                       completion_std_rel: float) -> list[str]:
    """The reasons of the fixed thresholds of ``config``."""
    reasons = []
    size = params.size_m
    if not success:
        reasons.append("the least-squares solver did not converge")
    if arc_rad < config.min_arc_rad:
        reasons.append(f"the motion covers only {math.degrees(arc_rad):.0f} deg of the orbit "
                       f"(need {math.degrees(config.min_arc_rad):.0f})")
    if rmse > config.max_rmse_ratio * size:
        reasons.append(f"the motion deviates from the fitted {params.shape.value} helix by "
                       f"{rmse:.2f} m rms ({100 * rmse / size:.0f}% of its size)")
    if not config.min_size_m <= size <= config.max_size_m:
        reasons.append(f"the fitted size {size:.2f} m is implausible "
                       f"(expected {config.min_size_m:g} to {config.max_size_m:g} m)")
    if std.get("size_rel", 0.0) > config.max_size_rel_std:
        reasons.append(f"the fitted size is uncertain ({100 * std['size_rel']:.0f}% std)")
    if std.get("axis_rad", 0.0) > config.max_axis_std_rad:
        reasons.append(f"the fitted axis is uncertain ({math.degrees(std['axis_rad']):.0f} deg std)")
    if not completion_std_rel <= config.max_completion_std_rel and math.isfinite(completion_std_rel):
        reasons.append(f"the completion is uncertain ({100 * completion_std_rel:.0f}% of the size, "
                       f"one sigma; allowed {100 * config.max_completion_std_rel:.0f}%)")
    return reasons


def _derived_std(shape: Shape, std: dict[str, float], params: HelixParams) -> dict[str, float]:
    out = dict(std)
    out["axis_rad"] = math.hypot(std["rot_x_rad"], std["rot_y_rad"])
    if shape is Shape.BOX:
        out["size_rel"] = math.hypot(std["half_size_a_m"], std["half_size_b_m"]) / (2 * params.size_m)
    else:
        out["size_rel"] = std["radius_m"] / params.radius_m
    return out


def finish(shape: Shape, params: HelixParams, x: np.ndarray, fun: np.ndarray, jac: np.ndarray,
           positions: np.ndarray, cost: float, success: bool, message: str, nfev: int,
           names: tuple[str, ...], method: str, loss: str, config: ReliabilityConfig,
           fun_w: np.ndarray | None = None, completion_std_rel: float = math.nan,
           completion_std_profile_rel: np.ndarray | None = None) -> FitResult:
    """Assemble a :class:`FitResult` (shared with the thesis baseline).

    ``fun`` (3n,) are the plain residuals (model - data); ``jac`` and ``fun_w`` the Jacobian
    and residuals the solver saw (robustly weighted, if so), used for ``param_std``.
    """
    res3 = fun.reshape(-1, 3)
    dist = np.sqrt(np.sum(res3**2, axis=1))
    rmse = float(np.sqrt(np.mean(dist**2)))
    std = param_std_from_jacobian(jac, fun if fun_w is None else fun_w, names)
    if shape is not None and "rot_x_rad" in std:
        std = _derived_std(shape, std, params)
    arc = _data_arc(params, positions)
    reason = assess(params, rmse, arc, std, success, config, completion_std_rel,
                    completion_std_profile_rel)
    return FitResult(params=params, x=np.asarray(x, dtype=float).copy(), cost=float(cost),
                     rmse=rmse, success=bool(success), message=str(message), nfev=int(nfev),
                     param_std=std, reliable=not reason, reason=reason, arc_rad=arc,
                     residual_m=dist, method=method, loss=loss,
                     completion_std_rel=float(completion_std_rel),
                     completion_std_profile_rel=completion_std_profile_rel)


def _across_path_variance(model: HelixModel, x: np.ndarray, jac: np.ndarray,
                          fun_data: np.ndarray, corr: float, fixed: tuple[int, ...],
                          n_points: int) -> np.ndarray | None:
    """Variance (m^2) across the path of the next revolution at ``n_points`` travelled angles
    evenly spaced over ``[0, 2 pi]``; ``None`` when the fit has no angular rate."""
    k = model.nrot + 3
    omega = float(x[k + 1])
    if not abs(omega) > 1e-9:
        return None
    free = np.array([j for j in range(jac.shape[1]) if j not in fixed], dtype=int)  # sorted
    jac = jac[:, free]
    m, n = jac.shape
    sigma2 = float(fun_data @ fun_data) / max(len(fun_data) - n, 1)
    lam, vec = np.linalg.eigh(jac.T @ jac)
    tol = max(float(lam[-1]), 0.0) * max(m, n) * 1e-12
    inv = np.where(lam > tol, 1.0 / np.maximum(lam, tol), 0.0)
    cov = (vec * inv) @ vec.T * (sigma2 * corr)
    s = np.linspace(0.0, TWO_PI, n_points)
    mf = model.with_tau(s / omega)
    jf = mf.jac(x).reshape(n_points, 3, -1)
    jf[:, :, k + 1] = 0.0
    jf = jf[:, :, free]
    pts = mf.positions(x)
    tan = unit_tangents(pts)
    jn = jf - tan[:, :, None] * np.einsum("ni,nij->nj", tan, jf)[:, None, :]  # across the path
    return np.einsum("nij,jk,nik->n", jn, cov, jn)


def completion_spread(model: HelixModel, x: np.ndarray, jac: np.ndarray, fun_data: np.ndarray,
                      corr: float, size_m: float, fixed: tuple[int, ...] = (),
                      n_points: int = 48) -> float:
    """One-sigma spread (fraction of ``size_m``) of the next revolution across its path.

    The parameter covariance ``(J^T J)^+ sigma^2 corr`` (``jac`` the solver's, prior rows
    included; ``corr`` the residuals' correlation length: a pilot's wander is not white) is
    pushed through the model's Jacobian at travelled angles ``s`` in ``[0, 2 pi]`` (fixed ``s``:
    the rate does not move the path), keeping the part across the path (along it the
    completion is only early or late). Parameters ``fixed`` (held by a decision) have no
    spread. The rms over the revolution, over ``size_m``.
    """
    return completion_spread_with_profile(model, x, jac, fun_data, corr, size_m, fixed,
                                          n_points)[0]


def completion_spread_with_profile(model: HelixModel, x: np.ndarray, jac: np.ndarray,
                                   fun_data: np.ndarray, corr: float, size_m: float,
                                   fixed: tuple[int, ...] = (), n_points: int = 48
                                   ) -> tuple[float, np.ndarray]:
    """:func:`completion_spread` and the spread at each of ``n_points`` travelled angles
    evenly spaced over ``[0, 2 pi]`` (fraction of ``size_m``; infinite without a rate or
    size): a completion of less than a revolution strays less than a whole one
    (:func:`spread_over`)."""
    var = None if not size_m > 0 else _across_path_variance(model, x, jac, fun_data, corr,
                                                           fixed, n_points)
    if var is None:
        return math.inf, np.full(n_points, math.inf)
    return (float(math.sqrt(max(float(np.mean(var)), 0.0)) / size_m),
            np.sqrt(np.maximum(var, 0.0)) / size_m)


def spread_over(profile: np.ndarray, revolutions: float) -> float:
    """The rms of a spread ``profile`` (evenly spaced over one revolution, see
    :func:`completion_spread_profile`) over its first ``revolutions`` (at most 1)."""
    prof = np.asarray(profile, dtype=float)
    if not np.all(np.isfinite(prof)):
        return math.inf
    k = max(2, int(math.ceil(min(max(revolutions, 0.0), 1.0) * (len(prof) - 1))) + 1)
    return float(math.sqrt(max(float(np.mean(prof[:k] ** 2)), 0.0)))



def correlation_length(res: np.ndarray) -> float:
    """Integrated autocorrelation length (samples, >= 1) of residual vectors (n, 3).

    A pilot's errors wander slowly, so neighbouring residuals are not independent: the
    Jacobian's standard errors shrink like ``1/sqrt(n)`` although the information grows only
    like ``n / correlation_length``. Sums the autocorrelation up to its first negative lag.
    """
    r = res - res.mean(axis=0)
    n = len(r)
    f = np.fft.rfft(r, 2 * n, axis=0)
    ac = np.fft.irfft(f.real**2 + f.imag**2, 2 * n, axis=0)[:n].sum(axis=1)
    if not ac[0] > 0:
        return 1.0
    ac = ac / ac[0]
    neg = np.flatnonzero(ac < 0)
    k = int(neg[0]) if len(neg) else n
    return float(min(max(1.0 + 2.0 * ac[1:k].sum(), 1.0), n))
