"""Shared value types used by every stage.

Conventions: SI units; world frame ENU (x east, y north, z up); body frame x forward,
y left, z up; arrays are time-major ``(n, 3)``; time is always passed in, never read
from a clock.
"""

from __future__ import annotations

from enum import StrEnum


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
