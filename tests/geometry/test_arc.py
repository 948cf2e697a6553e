"""Arc length along paths, angle wrapping and the yaw rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.geometry.arc import (
    cumulative_arc_length,
    path_length,
    segment_lengths,
    subsample_by_arc_length,
    unit_tangents,
)
from autocomplete3d.geometry.frames import (
    check_rotation,
    rot_z,
    rotation_from_euler,
    wrap_angle,
)


def test_arc_length_of_a_known_polyline():
    p = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]])
    np.testing.assert_array_equal(segment_lengths(p), [5.0, 0.0, 2.0])
    np.testing.assert_array_equal(cumulative_arc_length(p), [0.0, 5.0, 5.0, 7.0])
    assert path_length(p) == 7.0
    assert path_length(p[:1]) == 0.0 and cumulative_arc_length(p[:1]).tolist() == [0.0]


def test_arc_length_of_a_circle_and_its_tangents():
    s = np.linspace(0.0, 2 * math.pi, 2001)
    r = 3.0
    p = np.stack([r * np.cos(s), r * np.sin(s), 0.5 * s], axis=1)
    exact = math.hypot(r, 0.5) * 2 * math.pi
    assert path_length(p) == pytest.approx(exact, rel=1e-6)
    assert cumulative_arc_length(p)[-1] == pytest.approx(path_length(p), rel=1e-12)
    tan = unit_tangents(p)
    np.testing.assert_allclose(np.linalg.norm(tan, axis=1), 1.0, atol=1e-12)
    d = np.stack([-r * np.sin(s), r * np.cos(s), np.full_like(s, 0.5)], axis=1)
    np.testing.assert_allclose(tan[1:-1], (d / np.linalg.norm(d, axis=1, keepdims=True))[1:-1],
                               atol=1e-5)


def test_tangents_against_arc_length_point_the_same_way():
    s = np.linspace(0.0, 3.0, 40) ** 2  # uneven spacing along a helix
    p = np.stack([np.cos(s), np.sin(s), 0.2 * s], axis=1)
    by_arc = unit_tangents(p, cumulative_arc_length(p))
    np.testing.assert_allclose(np.linalg.norm(by_arc, axis=1), 1.0, atol=1e-12)
    assert np.all(np.sum(by_arc * unit_tangents(p), axis=1) > 0.99)


def test_a_path_that_stands_still_has_zero_tangents():
    p = np.zeros((5, 3))
    np.testing.assert_array_equal(unit_tangents(p), 0.0)


def test_subsampling_is_even_in_arc_length_and_keeps_the_ends():
    t = np.linspace(0.0, 1.0, 1000) ** 3  # dense at the start
    p = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    idx = subsample_by_arc_length(p, 11)
    assert idx[0] == 0 and idx[-1] == 999 and len(idx) <= 11
    np.testing.assert_allclose(np.diff(p[idx, 0]), 0.1, atol=0.01)
    np.testing.assert_array_equal(subsample_by_arc_length(p[:5], 11), np.arange(5))


def test_wrap_angle_keeps_the_angle_and_lands_within_pi():
    a = np.array([-10.0, -math.pi, -1.0, 0.0, 1.0, math.pi, 7.0, 100.0])
    w = wrap_angle(a)
    assert np.all(np.abs(w) <= math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle(1.0) == 1.0 and wrap_angle(2 * math.pi + 0.5) == pytest.approx(0.5)


@pytest.mark.parametrize("yaw", [-3.0, -0.4, 0.0, 1.2, 5.0])
def test_rotation_about_z_is_the_yaw_rotation(yaw):
    r = check_rotation(rot_z(yaw))
    np.testing.assert_allclose(r, rotation_from_euler(yaw, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-15)
