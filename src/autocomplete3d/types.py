"""Shared value types used by every stage.

Conventions: SI units; world frame ENU (x east, y north, z up); body frame x forward,
y left, z up; arrays are time-major ``(n, 3)``; time is always passed in, never read
from a clock.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np


class Shape(StrEnum):
    """The three motion primitives: an orbit round a cylinder, a cone or a box."""

    CYLINDER = "cylinder"
    CONE = "cone"
    BOX = "box"


#: Class order used by the classifier outputs and every probability vector.
SHAPES: tuple[Shape, ...] = (Shape.CYLINDER, Shape.CONE, Shape.BOX)
SHAPE_NAMES: tuple[str, ...] = tuple(s.value for s in SHAPES)


def parse_shape(name: str | Shape) -> Shape:
    """Return the :class:`Shape` named ``name``; raise ``ValueError`` naming it otherwise."""
    if isinstance(name, Shape):
        return name
    try:
        return Shape(str(name).lower())
    except ValueError:
        raise ValueError(
            f"unknown shape {name!r}; expected one of {', '.join(SHAPE_NAMES)}"
        ) from None


def check_times(t, n: int | None = None, min_samples: int = 2) -> np.ndarray:
    """``t`` as a float (n,) array of sample times, s; ``ValueError`` naming what is wrong.

    It must be one-dimensional, of length ``n`` when given (the samples it times), hold at
    least ``min_samples`` values, all finite, and increase strictly.
    """
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"t must be one-dimensional (n,), got shape {arr.shape}")
    if n is not None and len(arr) != n:
        raise ValueError(f"t must have shape ({n},) to match the samples, got {arr.shape}")
    if len(arr) < min_samples:
        raise ValueError(f"need at least {min_samples} samples, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("t contains NaN or infinite values")
    steps = np.diff(arr)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"t must be strictly increasing (sample {bad} is not after {bad - 1})")
    return arr


def read_only(a, dtype=float) -> np.ndarray:
    """A copy of ``a`` as an array of ``dtype`` that cannot be written: the arrays held by
    frozen records (flights, motions, primitives, approach legs)."""
    arr = np.array(a, dtype=dtype)
    arr.flags.writeable = False
    return arr
