"""Shared value types: shape names and the sample-time check every stage uses."""

from __future__ import annotations

import numpy as np
import pytest

from autocomplete3d.types import SHAPES, Shape, check_times, parse_shape


def test_parse_shape():
    assert parse_shape("Cone") is Shape.CONE
    assert parse_shape(Shape.BOX) is Shape.BOX
    assert [s.value for s in SHAPES] == ["cylinder", "cone", "box"]
    with pytest.raises(ValueError, match="unknown shape 'sphere'"):
        parse_shape("sphere")


def test_check_times_accepts_and_returns_floats():
    out = check_times([0, 1, 2.5], n=3)
    assert out.dtype == float and out.tolist() == [0.0, 1.0, 2.5]


@pytest.mark.parametrize(
    ("t", "n", "match"),
    [
        (np.zeros((2, 2)), None, "one-dimensional"),
        ([0.0, 1.0], 3, r"shape \(3,\)"),
        ([0.0], None, "at least 2 samples"),
        ([0.0, np.nan, 2.0], None, "NaN or infinite"),
        ([0.0, np.inf], None, "NaN or infinite"),
        ([0.0, 1.0, 1.0], None, r"strictly increasing \(sample 2 is not after 1\)"),
        ([0.0, 2.0, 1.0], None, "strictly increasing"),
    ],
)
def test_check_times_names_the_problem(t, n, match):
    with pytest.raises(ValueError, match=match):
        check_times(t, n)
