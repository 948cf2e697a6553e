"""Parametric helices, rotations and least-squares fits of partial motions.

``frames`` (rotation helpers), ``helices`` (:class:`HelixParams`, sampling), ``init`` (initial
guesses), ``fit`` (:func:`fit_helix`, :class:`FitResult`), ``thesis`` (the thesis's plain
method, :func:`fit_helix_thesis`, the baseline).
"""

from autocomplete3d.geometry.fit import (
    DEFAULT_CONE_MODEL,
    FitResult,
    ReliabilityConfig,
    fit_helix,
    fit_helix_thesis,
    parameter_names,
)
from autocomplete3d.geometry.helices import HelixParams, points_from_helix, sample_by_arc_length

__all__ = [
    "DEFAULT_CONE_MODEL",
    "FitResult",
    "HelixParams",
    "ReliabilityConfig",
    "fit_helix",
    "fit_helix_thesis",
    "parameter_names",
    "points_from_helix",
    "sample_by_arc_length",
]
