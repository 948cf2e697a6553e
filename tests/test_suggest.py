"""Display orientation: PCA major axis, heading sign by travel, the 8 thesis orientations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.suggest import (
    DISPLAY_ANGLES_DEG,
    DisplayOrientation,
    display_orientation,
    display_orientation_from_velocities,
    nearest_display_angle,
)


def _arc(heading_deg: float, n: int = 200) -> np.ndarray:
    """Half an orbit whose chord (the major axis) points along ``heading_deg``."""
    th = np.linspace(math.pi, 0.0, n)  # from (-r, 0) over the top to (+r, 0): travel along +x
    local = np.stack([3 * np.cos(th), 1.5 * np.sin(th), 0.02 * np.arange(n)], axis=1)
    h = math.radians(heading_deg)
    rot = np.array([[math.cos(h), -math.sin(h), 0], [math.sin(h), math.cos(h), 0], [0, 0, 1]])
    return local @ rot.T + [10.0, -4.0, 2.0]


@pytest.mark.parametrize("heading", [0.0, 30.0, 44.0, 46.0, 90.0, 180.0, 225.0, 300.0, 350.0])
def test_heading_follows_the_major_axis_and_the_travel(heading):
    d = display_orientation(_arc(heading))
    assert d.angle_deg == pytest.approx(heading, abs=1.0)
    assert d.nearest_deg == nearest_display_angle(heading)
    assert abs(np.linalg.norm(d.major_axis) - 1) < 1e-12
    # The reverse motion shows the opposite way.
    r = display_orientation(_arc(heading)[::-1])
    assert (r.angle_deg - d.angle_deg) % 360 == pytest.approx(180.0, abs=1e-6)


def test_nearest_display_angle_is_circular():
    assert nearest_display_angle(0.0) == 0 and nearest_display_angle(359.0) == 0
    assert nearest_display_angle(22.4) == 0 and nearest_display_angle(22.6) == 45
    assert nearest_display_angle(-30.0) == 315 and nearest_display_angle(700.0) == 0
    assert {nearest_display_angle(a) for a in range(0, 360, 5)} == set(DISPLAY_ANGLES_DEG)


def test_vertical_major_axis_falls_back_on_horizontal_travel():
    z = np.linspace(0.0, 10.0, 100)
    x = np.stack([0.1 * z, 0.1 * z, z], axis=1)
    x[:, :2] += np.random.default_rng(0).normal(scale=1e-3, size=(100, 2))
    d = display_orientation(x)
    assert d.nearest_deg == 45


def test_velocities_route_agrees_with_positions():
    x = _arc(120.0)
    t = np.linspace(0.0, 20.0, len(x))
    v = np.gradient(x, t, axis=0)
    a = display_orientation(x)
    b = display_orientation_from_velocities(t, v)
    assert abs(a.angle_deg - b.angle_deg) < 1.0 and a.nearest_deg == b.nearest_deg


def test_bad_inputs():
    with pytest.raises(ValueError, match="same point"):
        display_orientation(np.ones((10, 3)))
    with pytest.raises(ValueError, match="NaN"):
        display_orientation(np.array([[0, 0, 0], [1, np.nan, 0]]))
    with pytest.raises(ValueError, match="shape"):
        display_orientation(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="horizontal"):
        display_orientation(np.stack([np.zeros(5), np.zeros(5), np.arange(5.0)], axis=1))
    with pytest.raises(ValueError, match="nearest_deg"):
        DisplayOrientation(np.array([1.0, 0, 0]), 10.0, 10)
    with pytest.raises(ValueError, match="increasing"):
        display_orientation_from_velocities(np.zeros(3), np.ones((3, 3)))
