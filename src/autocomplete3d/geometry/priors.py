"""The priors of a helix fit, as extra least-squares rows after the data's.

Over a partial turn a tilted axis and a climb look alike, so the axis has a Gaussian prior
on its tilt from ``up`` (objects stand on the ground); a box's aspect a weak one, so a side
not yet flown does not slide freely; and, when the circled object is known, the fitted axis
line one on its offset from the object's (a pilot circles the object). Each prior row is a
deviation over the prior's sigma times the pilot's wander (:func:`wander_sigma`), so it weighs
against the data as a Gaussian prior would. Parameters the data do not show (a climb or a
cone's slope within the wander, :func:`unseen_parameters`) are held by stiff penalty rows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from autocomplete3d.geometry.model import HelixModel, parameter_names
from autocomplete3d.geometry.reliability import correlation_length
from autocomplete3d.types import Shape

__all__ = [
    "ASPECT_PRIOR_REL",
    "CONE_SLOPE_EVIDENCE",
    "CONE_SLOPE_PRIOR",
    "KNOWN_AXIS_PRIOR_RAD",
    "KNOWN_CENTRE_PRIOR_M",
    "MAX_CONE_SLOPE",
    "TILT_PRIOR_RAD",
    "PriorWeights",
    "aspect_rows",
    "centre_rows",
    "climb_rows",
    "initial_weights",
    "penalty_rows",
    "posterior_weights",
    "prior_rows",
    "tilt_rows",
    "unseen_parameters",
    "wander_sigma",
    "with_rows",
]

#: One-sigma prior (rad) on the orbit axis's tilt from the world vertical.
TILT_PRIOR_RAD = 0.15
#: Sigma (rad) of the tilt prior round an axis that is known (the circled object's, from a
#: scene or the caller), not guessed: the data can still move it by a degree or two.
KNOWN_AXIS_PRIOR_RAD = 0.02
#: Sigma (m) of the prior on the fitted axis line's offset from a known axis line (the
#: circled object's, from a scene): a pilot circles the object, within its standoff's wander.
#: Chosen with the simulated study's completions as flown.
KNOWN_CENTRE_PRIOR_M = 0.1
#: One-sigma prior on a box orbit's aspect, ``(a - b)`` over the mean half size: a side the
#: partial motion has not flown is otherwise free to slide (with the centre), a flat
#: direction the solver would settle in by rounding, and whose spread the completion's
#: uncertainty must include.
ASPECT_PRIOR_REL = 0.5
#: Steepest cone radius slope |dr/dz| kept (about a 63 deg half-angle).
MAX_CONE_SLOPE = 2.0
#: World radius slope ``dr/dz`` (m/m; negative narrows upward) a cone's orbit is held at when
#: its own slope does not stand out of the pilot's wander (or widens upward). Over half to
#: three quarters of a turn the radius changes with the height by about the standoff's
#: wander, so the slope is often not seen; 0 (a cylinder) is then the worst guess for a
#: cone, and a typical cone's slope a better one. Chosen with ``benchmarks/bench_fit.py``.
CONE_SLOPE_PRIOR = -0.3
#: Posterior standard errors by which a cone's radius slope must stand out of the pilot's
#: wander to be kept rather than held at a non-zero ``cone_slope_prior`` (a climb's test
#: uses ``evidence``, 2): over part of a turn the radius a pilot keeps wanders with the height
#: by chance, and a slope fitted to that completes worse than a typical cone's. A slope the
#: pilot's path makes plain is still kept. Chosen with ``benchmarks/bench_fit.py``.
CONE_SLOPE_EVIDENCE = 6.0


@dataclass(frozen=True)
class PriorWeights:
    """Weights of the prior rows (0: the prior is off): the pilot's wander over the prior's
    sigma (the aspect's in units of the size)."""

    aspect: float = 0.0
    tilt: float = 0.0
    centre: float = 0.0
    climb: float = 0.0

    @property
    def n_rows(self) -> int:
        """Rows the priors add after the data's (and after any held parameters' rows)."""
        return ((3 if self.tilt > 0 else 0) + (1 if self.aspect > 0 else 0)
                + (3 if self.centre > 0 else 0) + (1 if self.climb > 0 else 0))


def wander_sigma(res: np.ndarray, n_params: int) -> float:
    """The pilot's wander (m) from the solver's residual vectors (n, 3): their rms per degree
    of freedom, widened by their correlation length (each correlated stretch counts once)."""
    n3 = res.size
    return math.sqrt(float(np.sum(res * res)) / max(n3 - n_params, 1) * correlation_length(res))


def initial_weights(start_errors: list[float], first_size_m: float, box: bool,
                    centre_sigma_m: float | None) -> PriorWeights:
    """Weights for the starts' solves, before a fit says how much the pilot wanders.

    ``start_errors`` are the starts' initial rms errors (m), the first start's first. The
    known axis line's weight takes the best start's error for the wander, so the starts are
    solved (and ranked) with the prior rather than settling first in a basin off the object.
    A box's aspect takes a hundredth of the first start's error: enough to pin a flat
    direction without pulling the answer (the start's error is far above the fit's). The
    tilt prior waits for the fit.
    """
    centre = 0.0 if centre_sigma_m is None else min(start_errors) / float(centre_sigma_m)
    aspect = 0.0
    if box:
        aspect = 0.01 * start_errors[0] / (ASPECT_PRIOR_REL * max(first_size_m, 1e-6))
    return PriorWeights(aspect=aspect, tilt=0.0, centre=centre)


def posterior_weights(weights: PriorWeights, wander_m: float, size_m: float,
                      tilt_sigma_rad: float | None, centre_sigma_m: float | None,
                      climb_sigma_m_per_rad: float | None = None) -> PriorWeights:
    """The weights against the fitted wander (m) and size (m); ``None`` sigmas: no prior
    (the aspect's stays off if it was off)."""
    tilt, aspect, centre, climb = weights.tilt, weights.aspect, weights.centre, weights.climb
    if tilt_sigma_rad is not None:
        tilt = wander_m / float(tilt_sigma_rad)
    if aspect > 0:
        aspect = wander_m / (ASPECT_PRIOR_REL * max(size_m, 1e-6))
    if centre_sigma_m is not None:
        centre = wander_m / float(centre_sigma_m)
    if climb_sigma_m_per_rad is not None:
        climb = wander_m / float(climb_sigma_m_per_rad)
    return PriorWeights(aspect=aspect, tilt=tilt, centre=centre, climb=climb)


def prior_rows(m: HelixModel, weights: PriorWeights, up: np.ndarray | None,
               point_c: np.ndarray | None, nx: int, hold: Mapping[int, float] | None = None,
               hold_at: Mapping[int, float] | None = None) -> list:
    """The rows after the data's, in order: held parameters (weights ``hold``, values
    ``hold_at``, 0 where absent), the aspect's row, the tilt's 3, the centre's 3, the
    climb's."""
    rows = []
    if hold:
        rows.append(penalty_rows(hold, nx, {} if hold_at is None else hold_at))
    if weights.aspect > 0:
        rows.append(aspect_rows(m, weights.aspect))
    if weights.tilt > 0:
        rows.append(tilt_rows(m, up, weights.tilt))
    if weights.centre > 0:
        rows.append(centre_rows(m, up, point_c, weights.centre))
    if weights.climb > 0:
        rows.append(climb_rows(m, weights.climb))
    return rows


def unseen_parameters(m: HelixModel, x: np.ndarray, cost2: float, names: tuple[str, ...],
                      std: Mapping[str, float], corr: float, up: np.ndarray | None,
                      evidence: float, cone_slope_prior: float, cone_slope_evidence: float
                      ) -> tuple[dict[int, float], dict[int, float], tuple[str, ...]]:
    """Drift mistaken for a climb or a taper: the parameters of fit ``x`` to hold.

    A climb (and a cone's slope) is kept only if it stands out of the pilot's wander by
    ``evidence`` standard errors (``std`` from the Jacobian, widened by the residuals'
    correlation length ``corr``); a cone's climb is kept, since a level orbit round a cone is
    a cylinder's motion. A cone's slope is held if it widens upward, is steeper than
    :data:`MAX_CONE_SLOPE` (a near-zero climb's radius drift) or does not stand out by
    ``cone_slope_evidence`` standard errors; with ``up`` and a non-zero
    ``cone_slope_prior`` it is held at that world slope, and the climb where the data put it.
    ``cost2`` is the solver's squared residual norm.

    Returns the penalty weights and values by index of ``x`` (value 0 where absent) and the
    names held by the test (not the climb held beside a cone's slope).
    """
    cand = ([] if m.shape is Shape.CONE else ["pitch_m_per_rad"]) + (
        ["radius_slope"] if "radius_slope" in names else [])
    hold: dict[int, float] = {}
    hold_at: dict[int, float] = {}
    held: tuple[str, ...] = ()
    to_prior = up is not None and cone_slope_prior != 0.0
    for name in cand:
        j = names.index(name)
        se = std[name] * math.sqrt(corr)
        widening_up = False
        if name == "radius_slope" and up is not None:
            rot, _ = m.frame(x)
            k = m.nrot + 5
            widening_up = x[j] * np.sign(x[k]) * float(rot[:, 2] @ up) > 0
        steep = name == "radius_slope" and abs(x[j]) > MAX_CONE_SLOPE
        need = cone_slope_evidence if name == "radius_slope" and to_prior else evidence
        if widening_up or steep or not abs(x[j]) > need * se:
            hold[j] = 1e3 * math.sqrt(max(cost2, 1e-12) / max(abs(x[j]), 1e-6) ** 2 + 1.0)
            held += (name,)
    if hold and "radius_slope" in held and to_prior:
        j, jp = names.index("radius_slope"), names.index("pitch_m_per_rad")
        rot, _ = m.frame(x)
        hold_at[j] = cone_slope_prior * float(np.sign(x[m.nrot + 5]) * np.sign(rot[:, 2] @ up))
        hold[jp], hold_at[jp] = hold[j], float(x[jp])
    return hold, hold_at, held


def with_rows(fun, jac, extra: list):
    """``fun``/``jac`` with the rows of each ``(f_rows, j_rows)`` in ``extra`` appended, in
    order (one concatenation per call, however many priors)."""
    if not extra:
        return fun, jac

    def f(p):
        return np.concatenate([fun(p)] + [fr(p) for fr, _ in extra])

    def j(p):
        return np.vstack([jac(p)] + [jr(p) for _, jr in extra])

    return f, j


def penalty_rows(rows: dict[int, float], nx: int, at: Mapping[int, float]):
    """Rows ``w_j * (x_j - at_j)`` (and their Jacobian): hold ``x_j`` near ``at_j`` (0 where
    ``at`` has no entry; weight ``w_j``)."""
    idx = np.array(sorted(rows), dtype=int)
    w = np.array([rows[j] for j in idx])
    x0 = np.array([at.get(int(j), 0.0) for j in idx])
    jp = np.zeros((len(idx), nx))
    jp[np.arange(len(idx)), idx] = w
    return (lambda p: w * (p[idx] - x0)), (lambda p: jp)


def tilt_rows(m: HelixModel, up: np.ndarray, w: float):
    """Rows ``w (I - up up^T) axis`` (``w sin(tilt)`` in norm) and their Jacobian."""
    proj = np.eye(3) - np.outer(up, up)
    nrot = m.nrot

    def f(p):
        rot, _ = m.frame(p)
        return w * (proj @ rot[:, 2])

    def j(p):
        rot, _ = m.frame(p)
        jr = m.right_jacobian(p)
        rows = np.zeros((3, len(p)))
        for k in range(nrot):  # d(R e_z)/dw_k = R ((J_r e_k) x e_z)
            a = jr[:, k]
            rows[:, k] = w * (proj @ (rot @ np.array([a[1], -a[0], 0.0])))
        return rows

    return f, j


def centre_rows(m: HelixModel, up: np.ndarray, point_c: np.ndarray, w: float):
    """Rows ``w (I - up up^T) (origin - point_c)`` and their Jacobian: the offset, across the
    known axis ``up``, of the helix origin (a point on the fitted axis, at the last sample's
    height) from the known axis line through ``point_c`` (centred frame)."""
    proj = np.eye(3) - np.outer(up, up)
    nrot = m.nrot
    jcols = w * (proj @ m.r0)  # origin = r0 @ x[nrot:nrot + 3]

    def f(p):
        _, tr = m.frame(p)
        return w * (proj @ (tr - point_c))

    def j(p):
        rows = np.zeros((3, len(p)))
        rows[:, nrot: nrot + 3] = jcols
        return rows

    return f, j


def climb_rows(m: HelixModel, w: float):
    """The row ``w * pitch`` (m per rad of the climb along the fitted axis) and its Jacobian:
    a zero-mean Gaussian prior on the climb."""
    j = parameter_names(m.shape, m.cone_model).index("pitch_m_per_rad")

    def f(p):
        return [w * p[j]]

    def jf(p):
        row = np.zeros((1, len(p)))
        row[0, j] = w
        return row

    return f, jf


def aspect_rows(m: HelixModel, w: float):
    """The row ``w (|a| - |b|)`` (a box's two half sizes) and its Jacobian."""
    ja = m.nrot + 5

    def f(p):
        return [w * (abs(p[ja]) - abs(p[ja + 1]))]

    def j(p):
        row = np.zeros((1, len(p)))
        row[0, ja] = w * (1.0 if p[ja] >= 0 else -1.0)
        row[0, ja + 1] = -w * (1.0 if p[ja + 1] >= 0 else -1.0)
        return row

    return f, j
