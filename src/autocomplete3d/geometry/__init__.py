"""Parametric helices, rotations and least-squares fits of partial motions.

``frames`` (rotation and angle helpers), ``arc`` (arc length along a path), ``helices``
(:class:`HelixParams`, sampling), ``init`` (initial guesses), ``options``
(:class:`FitOptions`, the motion's checks), ``model`` (the fitted helix's positions and
Jacobian), ``priors`` (the fit's priors), ``reliability`` (:class:`FitResult`, how far a fit
can be trusted), ``fit`` (:func:`fit_helix`, its stages), ``thesis`` (the thesis's plain
method, :func:`fit_helix_thesis`, the baseline).
"""

from autocomplete3d.geometry.fit import (
    DEFAULT_CONE_MODEL,
    FitOptions,
    FitResult,
    ReliabilityConfig,
    fit_helix,
    fit_helix_thesis,
    parameter_names,
)
from autocomplete3d.geometry.helices import HelixParams, points_from_helix, sample_by_arc_length

__all__ = [
    "DEFAULT_CONE_MODEL",
    "FitOptions",
    "FitResult",
    "HelixParams",
    "ReliabilityConfig",
    "fit_helix",
    "fit_helix_thesis",
    "parameter_names",
    "points_from_helix",
    "sample_by_arc_length",
]
