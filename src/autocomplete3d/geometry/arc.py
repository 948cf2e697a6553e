"""Arc length along a sampled path (n, 3) m: one function per idea, shared by the fitter,
the helices' sampling and the resampling of polylines."""

from __future__ import annotations

import numpy as np

__all__ = [
    "arc_from_segments",
    "cumulative_arc_length",
    "path_length",
    "segment_lengths",
    "subsample_by_arc_length",
    "unit_tangents",
]


def segment_lengths(points: np.ndarray) -> np.ndarray:
    """Lengths (n - 1,) m of the segments between consecutive points (n, 3)."""
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


def arc_from_segments(lengths: np.ndarray) -> np.ndarray:
    """Arc length (n,) m at each point from the lengths (n - 1,) m of the segments between
    them (:func:`segment_lengths`, perhaps filtered); 0 first."""
    return np.concatenate([[0.0], np.cumsum(lengths)])


def cumulative_arc_length(points: np.ndarray) -> np.ndarray:
    """Arc length (n,) m from the first point to each point (n, 3) along the path; 0 first."""
    return arc_from_segments(segment_lengths(points))


def path_length(points: np.ndarray) -> float:
    """Total length (m) of the path through the points (n, 3)."""
    return float(np.sum(segment_lengths(points)))


def unit_tangents(points: np.ndarray, arc: np.ndarray | None = None) -> np.ndarray:
    """Unit tangents (n, 3) of the path by central differences (0 where it stands still):
    against the sample index, or against ``arc`` (n,), e.g. :func:`cumulative_arc_length`,
    strictly increasing."""
    tan = np.gradient(points, axis=0) if arc is None else np.gradient(points, arc, axis=0)
    tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
    return tan


def subsample_by_arc_length(positions: np.ndarray, max_points: int) -> np.ndarray:
    """Indices (k,) of at most ``max_points`` samples evenly spaced along the path (n, 3),
    first and last included; all indices when there are not more samples than that."""
    n = len(positions)
    if n <= max_points:
        return np.arange(n)
    cum = cumulative_arc_length(positions)
    idx = np.searchsorted(cum, np.linspace(0.0, cum[-1], max_points))
    idx = np.unique(np.clip(idx, 0, n - 1))
    idx[0], idx[-1] = 0, n - 1
    return np.unique(idx)
