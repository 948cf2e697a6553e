"""Flight metrics: time, distance, smoothness (turning independent of sample rate), clearance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.metrics import (
    FlightMetrics,
    flight_metrics,
    min_clearance_m,
    path_length_m,
    resample_by_arc_length,
    smoothness_rad,
)
from autocomplete3d.sim.world import Cylinder, Scene


def circle(n, radius=3.0, revs=1.0):
    s = np.linspace(0.0, 2 * math.pi * revs, n)
    return np.column_stack([radius * np.cos(s), radius * np.sin(s), np.full(n, 2.0)])


def test_circle_turns_two_pi_whatever_the_sample_rate():
    for n in (200, 2000, 20000):
        assert smoothness_rad(circle(n)) == pytest.approx(2 * math.pi, rel=0.02)


def test_hovering_and_straight_lines_add_no_turning():
    line = np.column_stack([np.linspace(0, 10, 50), np.zeros(50), np.ones(50)])
    assert smoothness_rad(line) == pytest.approx(0.0, abs=1e-9)
    hover = np.repeat(circle(300), 5, axis=0)  # five samples at each place
    assert smoothness_rad(hover) == pytest.approx(smoothness_rad(circle(300)), rel=1e-9)


def test_zigzag_turning_is_the_sum_of_its_corners():
    # Four legs of 2 m with 90 degree corners: 3 corners of pi/2 (a corner may be split
    # over two resampled segments, the sum stays the same).
    pts = np.array([[0, 0, 1], [2, 0, 1], [2, 2, 1], [4, 2, 1], [4, 4, 1]], dtype=float)
    assert smoothness_rad(pts, spacing_m=0.5) == pytest.approx(3 * math.pi / 2, rel=1e-9)


def test_wobble_makes_a_path_less_smooth():
    rng = np.random.default_rng(0)
    clean = circle(2000)
    noisy = clean + 0.05 * rng.standard_normal(clean.shape)
    assert smoothness_rad(noisy) > 1.5 * smoothness_rad(clean)


def test_resampling_spacing_and_ends():
    q = resample_by_arc_length(circle(5000), 0.25)
    d = np.linalg.norm(np.diff(q, axis=0), axis=1)
    assert d[:-1] == pytest.approx(0.25, rel=1e-3)
    np.testing.assert_allclose(q[-1], circle(5000)[-1])


def test_length_and_clearance():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=float)
    assert path_length_m(square) == pytest.approx(4.0)
    cyl = Cylinder(radius=1.0, height=5.0)
    pts = circle(100, radius=3.0)
    assert min_clearance_m(pts, Scene((cyl,)), vehicle_radius_m=0.3) == pytest.approx(1.7)


def test_flight_metrics_record():
    pts = circle(400)
    t = np.linspace(0.0, 20.0, 400)
    m = flight_metrics(t, pts, scene=Scene((Cylinder(1.0, 5.0),)), vehicle_radius_m=0.3)
    assert m.duration_s == 20.0
    assert m.distance_m == pytest.approx(2 * math.pi * 3.0, rel=1e-3)
    assert m.min_clearance_m == pytest.approx(1.7)
    assert flight_metrics(t, pts).min_clearance_m is None
    assert set(m.to_dict()) == {"duration_s", "distance_m", "smoothness_rad",
                                "min_clearance_m", "spacing_m"}
    with pytest.raises(ValueError, match="distance_m"):
        FlightMetrics(1.0, -1.0, 0.0, None)
    with pytest.raises(ValueError, match="positions"):
        flight_metrics(t, pts[:, :2])
    with pytest.raises(ValueError, match="spacing_m"):
        smoothness_rad(pts, spacing_m=0.0)
