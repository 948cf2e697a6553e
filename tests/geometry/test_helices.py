"""Helices and rotation helpers: shape, direction, pitch, sampling, canonical form, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.geometry.frames import (
    check_rotation,
    euler_from_rotation,
    orthonormalize,
    random_rotation,
    right_jacobian,
    rotation_from_axis,
    rotation_from_euler,
    rotation_from_rotvec,
    rotvec_from_rotation,
)
from autocomplete3d.geometry.helices import (
    HelixParams,
    points_from_helix,
    random_helix,
    resample_polyline,
    rounded_rectangle,
    rounded_rectangle_jac,
    rounded_rectangle_perimeter,
    sample_by_arc_length,
)
from autocomplete3d.geometry.init import box_u_from_angle
from autocomplete3d.geometry.thesis import thesis_local
from autocomplete3d.types import Shape

I3 = np.eye(3)
Z3 = np.zeros(3)


# ------------------------------------------------------------------ frames
def test_euler_and_rotvec_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(50):
        r = random_rotation(rng)
        check_rotation(r)
        np.testing.assert_allclose(rotation_from_euler(*euler_from_rotation(r)), r, atol=1e-12)
        np.testing.assert_allclose(rotation_from_rotvec(rotvec_from_rotation(r)), r, atol=1e-9)
    # Near a half turn and at gimbal lock.
    r = rotation_from_rotvec(np.array([0.0, math.pi - 1e-7, 0.0]))
    np.testing.assert_allclose(rotation_from_rotvec(rotvec_from_rotation(r)), r, atol=1e-6)
    r = rotation_from_euler(0.3, math.pi / 2, 0.0)
    np.testing.assert_allclose(rotation_from_euler(*euler_from_rotation(r)), r, atol=1e-9)


def test_rotation_from_axis_maps_z_to_the_axis_minimally():
    rng = np.random.default_rng(1)
    for a in [*rng.normal(size=(20, 3)), np.array([0, 0, -1.0]), np.array([0, 0, 2.0])]:
        r = rotation_from_axis(a)
        check_rotation(r)
        np.testing.assert_allclose(r[:, 2], a / np.linalg.norm(a), atol=1e-12)
        # Minimal: the rotation axis is perpendicular to z (no twist about z).
        w = rotvec_from_rotation(r)
        assert abs(w[2]) < 1e-9
    with pytest.raises(ValueError, match="zero length"):
        rotation_from_axis(np.zeros(3))


def test_check_rotation_rejects_reflections_and_skew():
    with pytest.raises(ValueError, match="proper rotation"):
        check_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="orthonormal"):
        check_rotation(np.eye(3) * 1.1)
    with pytest.raises(ValueError, match="shape"):
        check_rotation(np.eye(2))
    check_rotation(orthonormalize(np.eye(3) + 0.01 * np.random.default_rng(2).normal(size=(3, 3))))


# ------------------------------------------------------------------ helices
def test_cylinder_radius_pitch_and_direction():
    for direction in (1, -1):
        p = HelixParams(Shape.CYLINDER, I3, [1.0, 2.0, 3.0], radius_m=2.5, pitch_m_per_rad=0.2,
                        direction=direction)
        s = np.linspace(0.0, 3 * math.pi, 200)
        x = points_from_helix(p, s)
        np.testing.assert_allclose(np.hypot(x[:, 0] - 1, x[:, 1] - 2), 2.5)
        np.testing.assert_allclose(x[:, 2] - 3.0, 0.2 * s)
        r, v = x[:-1, :2] - [1, 2], np.diff(x[:, :2], axis=0)
        lz = r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]  # angular momentum about +z
        assert np.all(np.sign(lz) == direction)


def test_cone_radius_models():
    s = np.linspace(0.0, 2 * math.pi, 100)
    lin = HelixParams(Shape.CONE, I3, Z3, radius_m=4.0, pitch_m_per_rad=0.1, radius_slope=-0.5)
    x = points_from_helix(lin, s)
    np.testing.assert_allclose(np.hypot(*x[:, :2].T), 4.0 - 0.5 * x[:, 2], atol=1e-12)
    level = HelixParams(Shape.CONE, I3, Z3, radius_m=4.0, radius_slope=-0.5)
    np.testing.assert_allclose(np.hypot(*points_from_helix(level, s)[:, :2].T), 4.0)
    exp = HelixParams(Shape.CONE, I3, Z3, radius_m=4.0, pitch_m_per_rad=0.1, taper_per_rad=0.05,
                      cone_model="exponential")
    np.testing.assert_allclose(np.hypot(*points_from_helix(exp, s)[:, :2].T),
                               4.0 * np.exp(-0.05 * s), atol=1e-12)


def test_linear_cone_stops_at_its_apex():
    p = HelixParams(Shape.CONE, I3, Z3, radius_m=1.0, pitch_m_per_rad=0.5, radius_slope=-1.0)
    rho = np.hypot(*points_from_helix(p, np.array([1.0, 2.0, 3.0, 5.0]))[:, :2].T)
    np.testing.assert_allclose(rho, [0.5, 0.0, 0.0, 0.0], atol=1e-12)


def test_rounded_rectangle_limits_perimeter_and_constant_speed():
    u = np.linspace(0.0, 2 * math.pi, 4001)
    sharp = rounded_rectangle(3.0, 2.0, 0.0, u)
    on_edge = np.isclose(np.abs(sharp[:, 0]), 3.0) | np.isclose(np.abs(sharp[:, 1]), 2.0)
    assert on_edge.all() and np.all(np.abs(sharp[:, 0]) <= 3 + 1e-12)
    circle = rounded_rectangle(2.0, 2.0, 2.0, u)
    np.testing.assert_allclose(np.hypot(*circle.T), 2.0, atol=1e-12)
    for a, b, rc in [(3.0, 2.0, 0.0), (3.0, 2.0, 0.7), (5.0, 1.0, 1.0)]:
        xy = rounded_rectangle(a, b, rc, u)
        gaps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        per = rounded_rectangle_perimeter(a, b, rc)
        assert abs(gaps.sum() - per) < 1e-4 * per
        # Perimeter-fraction parameter: equal steps in u are equal steps along the path
        # (chords across a corner are a little shorter).
        np.testing.assert_allclose(gaps, per / 4000, rtol=2e-3)
        np.testing.assert_allclose(xy[0], [a, 0.0], atol=1e-12)
    # Anticlockwise: the first quarter goes up the +x side.
    assert rounded_rectangle(3.0, 2.0, 0.5, np.array([0.1]))[0, 1] > 0


@pytest.mark.parametrize("a, b, rc", [(3.0, 2.0, 0.5), (2.0, 5.0, 1.9), (4.0, 4.0, 0.0), (1.0, 3.0, 0.3)])
def test_rounded_rectangle_derivatives_match_central_differences(a, b, rc):
    u = np.random.default_rng(0).uniform(-7.0, 14.0, 2000)
    xy, d = rounded_rectangle_jac(a, b, rc, u)
    np.testing.assert_allclose(xy, rounded_rectangle(a, b, rc, u), atol=1e-12)
    h = 1e-6
    for j, (du, da, db, dr) in enumerate(np.eye(4) * h):
        fd = (rounded_rectangle(a + da, b + db, rc + dr, u + du)
              - rounded_rectangle(a - da, b - db, rc - dr, u - du)) / (2 * h)
        if j == 3 and rc == 0.0:  # rc is clipped at 0: one-sided
            fd = (rounded_rectangle(a, b, h, u) - rounded_rectangle(a, b, 0.0, u)) / h
        np.testing.assert_allclose(d[:, :, j], fd, atol=2e-5)


@pytest.mark.parametrize("a, b, rc", [(3.0, 2.0, 0.5), (2.0, 5.0, 2.0), (4.0, 4.0, 0.0), (5.0, 1.0, 0.99)])
def test_box_parameter_from_polar_angle_inverts_the_rectangle(a, b, rc):
    u = np.random.default_rng(1).uniform(0.0, 2 * math.pi, 3000)
    xy = rounded_rectangle(a, b, rc, u)
    got = box_u_from_angle(a, b, rc, np.arctan2(xy[:, 1], xy[:, 0]))
    np.testing.assert_allclose(np.mod(got - u + math.pi, 2 * math.pi) - math.pi, 0.0, atol=1e-9)


def test_thesis_box_equation_traces_the_sharp_rectangle():
    t = np.linspace(0.0, 2 * math.pi, 2001)
    xy = thesis_local(Shape.BOX, np.array([3.0, 2.0, 0.0]), t)[:, :2]
    assert np.all(np.isclose(np.abs(xy[:, 0]), 3.0) | np.isclose(np.abs(xy[:, 1]), 2.0))
    # One side per quarter turn: 2 pi covers the whole rectangle once.
    ang = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    assert abs(ang[-1] - ang[0] - 2 * math.pi) < 1e-6


@pytest.mark.parametrize("shape", list(Shape))
def test_canonical_form_is_the_same_curve_with_the_axis_up(shape):
    rng = np.random.default_rng(3)
    for _ in range(10):
        p = random_helix(rng, shape)
        c = p.canonical()
        assert c.axis[2] >= 0
        s = np.linspace(-3.0, 3.0, 50)
        np.testing.assert_allclose(c.points(s), p.points(s), atol=1e-9)
        assert c.canonical() is c


def test_sample_by_arc_length_spacing_and_ends():
    p = HelixParams(Shape.BOX, I3, Z3, half_sizes_m=(3.0, 2.0), corner_radius_m=0.5,
                    pitch_m_per_rad=0.1)
    pts = sample_by_arc_length(p, 0.0, 2 * math.pi, 0.1)
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert gaps.max() <= 0.1 + 1e-12 and gaps.min() > 0.09
    np.testing.assert_allclose(pts[0], p.points(np.array([0.0]))[0])
    np.testing.assert_allclose(pts[-1], p.points(np.array([2 * math.pi]))[0], atol=1e-9)
    with pytest.raises(ValueError, match="s0 < s1"):
        sample_by_arc_length(p, 1.0, 0.0, 0.1)
    with pytest.raises(ValueError, match="spacing_m"):
        resample_polyline(pts, 0.0)


def test_positions_at_times_use_the_angular_rate():
    p = HelixParams(Shape.CYLINDER, I3, Z3, radius_m=2.0, pitch_m_per_rad=0.5,
                    angular_rate_radps=0.25, t_ref_s=10.0)
    np.testing.assert_allclose(p.s_at(np.array([10.0, 14.0])), [0.0, 1.0])
    np.testing.assert_allclose(p.positions_at(np.array([14.0]))[0, 2], 0.5)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(shape="cylinder", radius_m=0.0), "radius_m"),
        (dict(shape="cone", radius_m=-1.0), "radius_m"),
        (dict(shape="box", half_sizes_m=(1.0, 0.0)), "half_sizes_m"),
        (dict(shape="box", half_sizes_m=(1.0, 2.0), corner_radius_m=1.5), "corner_radius_m"),
        (dict(shape="cylinder", radius_m=1.0, direction=0), "direction"),
        (dict(shape="cylinder", radius_m=1.0, angular_rate_radps=-1.0), "angular_rate_radps"),
        (dict(shape="cylinder", radius_m=float("nan")), "radius_m"),
        (dict(shape="cone", radius_m=1.0, cone_model="cubic"), "cone_model"),
        (dict(shape="sphere", radius_m=1.0), "unknown shape"),
    ],
)
def test_helix_params_reject_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HelixParams(rotation=I3, translation=Z3, **kwargs)


def test_helix_params_reject_bad_pose():
    with pytest.raises(ValueError, match="translation"):
        HelixParams(Shape.CYLINDER, I3, [0.0, np.nan, 0.0], radius_m=1.0)
    with pytest.raises(ValueError, match="rotation"):
        HelixParams(Shape.CYLINDER, np.diag([1.0, 1.0, -1.0]), Z3, radius_m=1.0)
    with pytest.raises(ValueError, match="travelled angles"):
        points_from_helix(HelixParams(Shape.CYLINDER, I3, Z3, radius_m=1.0), np.array([np.nan]))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("scale", [1e-8, 1e-3, 0.5, 2.5])
def test_right_jacobian_is_the_derivative_of_the_exponential(seed, scale):
    """exp(w + h dw) = exp(w) exp(h J_r(w) dw) to first order in h, at small and large angles."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=3)
    w *= scale / np.linalg.norm(w)
    dw = rng.normal(size=3)
    h = 1e-6
    lhs = rotation_from_rotvec(w + h * dw)
    rhs = rotation_from_rotvec(w) @ rotation_from_rotvec(h * right_jacobian(w) @ dw)
    assert np.max(np.abs(lhs - rhs)) < 1e-10
    naive = rotation_from_rotvec(w) @ rotation_from_rotvec(h * dw)  # J_r = I: wrong unless w ~ 0
    if scale > 0.1:
        assert np.max(np.abs(lhs - naive)) > 1e-8
