"""Tests of the simulated world: exact signed distances, rigid-motion invariance, scenes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from autocomplete3d.sim.world import (
    Box,
    Cone,
    Cylinder,
    Pose,
    Scene,
    primitive_from_dict,
    random_primitive,
)
from autocomplete3d.types import SHAPES, Shape

FAST = settings(max_examples=40, deadline=None)


def _primitive(seed: int, kind: Shape, max_tilt_rad: float = math.pi) -> Cylinder | Cone | Box:
    rng = np.random.default_rng(seed)
    return random_primitive(rng, kind, rng.uniform(-20, 20, size=3), max_tilt_rad)


def _points_around(prim, rng: np.random.Generator, n: int = 300) -> np.ndarray:
    """Points in a cube around the primitive, many of them inside it."""
    r = prim.bounding_radius
    scale = np.where(np.arange(n) % 2 == 0, 1.3 * r, 0.4 * r)[:, None]
    return prim.centroid() + scale * rng.uniform(-1.0, 1.0, size=(n, 3))


# ------------------------------------------------------------------ hand-computed values
def test_cylinder_hand_values():
    cyl = Cylinder(2.0, 4.0)
    pts = [[3, 0, 2], [0, 0, 2], [0, 0, 1], [3, 0, 5], [0, 0, -1], [1, 0, 5], [0, 2, 4]]
    expected = [1.0, -2.0, -1.0, math.sqrt(2.0), 1.0, 1.0, 0.0]
    np.testing.assert_allclose(cyl.signed_distance(pts), expected, atol=1e-12)


def test_cone_hand_values():
    # base radius 3, height 4: slant length 5, slant line 4 rho + 3 z = 12.
    cone = Cone(3.0, 4.0)
    pts = [
        [0, 0, 5],  # above the apex
        [0, 0, 1],  # inside, nearest the base
        [0, 0, 3],  # inside, nearest the slant: |3*3 - 12| / 5
        [0, 0.3, 3.5],  # inside near the apex: |4*0.3 + 3*3.5 - 12| / 5 < 3.5
        [4, 0, -1],  # below the base rim
        [5, 0, -1],  # rim region
        [5.5, 0, 5],  # 5 m along the outward slant normal from (1.5, 2)
        [0, 0, -2],  # below the base centre
        [1, 0, -0.5],  # below the base disk
        [0, 0, 0],  # on the base
        [1.5, 0, 2],  # on the slant
    ]
    expected = [1.0, -1.0, -0.6, -0.06, math.sqrt(2), math.sqrt(5), 5.0, 2.0, 0.5, 0, 0]
    np.testing.assert_allclose(cone.signed_distance(pts), expected, atol=1e-12)


def test_box_hand_values():
    box = Box(2.0, 4.0, 6.0)  # x in [-1, 1], y in [-2, 2], z in [0, 6]
    pts = [[0, 0, 3], [2, 0, 3], [2, 3, 3], [2, 3, 7], [0, 0, 0.5], [0, -1.5, 3], [1, 2, 6]]
    expected = [-1.0, 1.0, math.sqrt(2), math.sqrt(3), -0.5, -0.5, 0.0]
    np.testing.assert_allclose(box.signed_distance(pts), expected, atol=1e-12)


def test_tilted_primitives_hand_values():
    lying = Cylinder(2.0, 4.0, Pose.from_axis([0, 0, 0], [1, 0, 0]))  # axis along world x
    np.testing.assert_allclose(lying.signed_distance([[2, 0, 5], [-1, 0, 0], [2, 0, 0]]),
                               [3.0, 1.0, -2.0], atol=1e-12)
    upside_down = Cone(3.0, 4.0, Pose.from_axis([0, 0, 10], [0, 0, -1]))  # apex at z = 6
    assert upside_down.signed_distance([0, 0, 5]) == pytest.approx(1.0)
    np.testing.assert_allclose(upside_down.top_center, [0, 0, 6], atol=1e-12)


def test_single_point_returns_float_and_batch_agrees():
    cone = _primitive(3, Shape.CONE)
    pts = _points_around(cone, np.random.default_rng(0), 20)
    batch = cone.signed_distance(pts)
    singles = [cone.signed_distance(p) for p in pts]
    assert all(isinstance(s, float) for s in singles)
    np.testing.assert_allclose(batch, singles, rtol=0, atol=1e-12)
    assert cone.closest_point(pts[0]).shape == (3,)
    assert cone.signed_distance(np.zeros((0, 3))).shape == (0,)


# ------------------------------------------------------------- brute force (independent)
def _surface_samples(prim, spacing: float) -> np.ndarray:
    """Dense local surface samples built from the definitions (no 2D reduction)."""
    if isinstance(prim, Box):
        h = np.array([prim.size_x, prim.size_y, prim.size_z]) / 2
        axes = [np.arange(-hi, hi + spacing, spacing).clip(-hi, hi) for hi in h]
        out = []
        for k in range(3):
            others = [axes[j] for j in range(3) if j != k]
            g = np.stack(np.meshgrid(*others, indexing="ij"), -1).reshape(-1, 2)
            for sign in (-1, 1):
                p = np.insert(g, k, sign * h[k], axis=1)
                out.append(p)
        return np.concatenate(out) + [0, 0, h[2]]
    r0 = prim.radius if isinstance(prim, Cylinder) else prim.base_radius
    h = prim.height
    out = []
    for radius_fn, z in (("disk", 0.0), ("disk_top", h)):
        if radius_fn == "disk_top" and isinstance(prim, Cone):
            continue
        for rho in np.arange(0, r0 + spacing, spacing).clip(0, r0):
            n = max(1, int(2 * math.pi * rho / spacing))
            a = np.linspace(0, 2 * math.pi, n, endpoint=False)
            out.append(np.column_stack([rho * np.cos(a), rho * np.sin(a), np.full(n, z)]))
    for z in np.arange(0, h + spacing, spacing).clip(0, h):
        rho = r0 if isinstance(prim, Cylinder) else r0 * (1 - z / h)
        n = max(1, int(2 * math.pi * rho / spacing))
        a = np.linspace(0, 2 * math.pi, n, endpoint=False)
        out.append(np.column_stack([rho * np.cos(a), rho * np.sin(a), np.full(n, z)]))
    return np.concatenate(out)


@pytest.mark.parametrize("kind", SHAPES)
def test_distance_matches_brute_force_on_dense_surface(kind):
    prim = random_primitive(np.random.default_rng(11), kind, [1.0, -2.0, 0.5], math.pi)
    spacing = 0.05
    tree = cKDTree(prim.pose.world_from_local(_surface_samples(prim, spacing)))
    pts = _points_around(prim, np.random.default_rng(12), 400)
    brute, _ = tree.query(pts)
    sd = prim.signed_distance(pts)
    # Exact distance is never more than the sampled one, and at most a sample gap less.
    assert np.all(np.abs(sd) <= brute + 1e-9)
    assert np.all(brute - np.abs(sd) < spacing)
    assert np.sum(sd < 0) > 10 and np.sum(sd > 0) > 100


# ------------------------------------------------------------------------ invariants
@FAST
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(SHAPES))
def test_signed_distance_invariant_under_rigid_motion(seed, kind):
    rng = np.random.default_rng(seed)
    prim = _primitive(seed, kind)
    pts = _points_around(prim, rng)
    motion = Pose.random(rng, rng.uniform(-50, 50, size=3), max_tilt_rad=math.pi)
    moved = prim.transformed(motion)
    np.testing.assert_allclose(
        moved.signed_distance(motion.world_from_local(pts)), prim.signed_distance(pts),
        atol=1e-9,
    )
    # Closest points move with the primitive (equivariance).
    np.testing.assert_allclose(
        moved.closest_point(motion.world_from_local(pts)),
        motion.world_from_local(prim.closest_point(pts)), atol=1e-8,
    )
    np.testing.assert_allclose(moved.centroid(), motion.world_from_local(prim.centroid()),
                               atol=1e-9)


@FAST
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(SHAPES))
def test_closest_point_is_on_surface_at_distance_abs_sd(seed, kind):
    rng = np.random.default_rng(seed)
    prim = _primitive(seed, kind)
    pts = _points_around(prim, rng)
    sd = prim.signed_distance(pts)
    c = prim.closest_point(pts)
    np.testing.assert_allclose(prim.signed_distance(c), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(pts - c, axis=1), np.abs(sd), atol=1e-9)
    # Points moved along (p - c) toward the surface keep consistent distances (1-Lipschitz).
    mid = 0.5 * (pts + c)
    np.testing.assert_allclose(np.abs(prim.signed_distance(mid)), 0.5 * np.abs(sd), atol=1e-9)


@FAST
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(SHAPES))
def test_signed_distance_is_one_lipschitz_and_inside_is_inside_bounding_sphere(seed, kind):
    rng = np.random.default_rng(seed)
    prim = _primitive(seed, kind)
    a = _points_around(prim, rng, 200)
    b = a + rng.normal(scale=0.5, size=a.shape)
    diff = np.abs(prim.signed_distance(a) - prim.signed_distance(b))
    assert np.all(diff <= np.linalg.norm(a - b, axis=1) + 1e-9)
    inside = a[prim.signed_distance(a) < 0]
    assert np.all(np.linalg.norm(inside - prim.centroid(), axis=1) <= prim.bounding_radius)


@FAST
@given(seed=st.integers(0, 2**32 - 1))
def test_pose_round_trips(seed):
    rng = np.random.default_rng(seed)
    pose = Pose.random(rng, rng.normal(size=3) * 10, max_tilt_rad=math.pi)
    pts = rng.normal(size=(50, 3)) * 10
    np.testing.assert_allclose(pose.local_from_world(pose.world_from_local(pts)), pts,
                               atol=1e-9)
    np.testing.assert_allclose(pose.compose(pose.inverse()).rotation, np.eye(3), atol=1e-12)
    assert Pose.from_dict(json.loads(json.dumps(pose.to_dict()))) == pose
    assert np.isclose(np.linalg.det(pose.rotation), 1.0)


def test_pose_from_axis_and_random_tilt():
    for axis in ([0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.2, 0.5]):
        pose = Pose.from_axis([1, 2, 3], axis)
        np.testing.assert_allclose(pose.rotation[:, 2], np.array(axis) / np.linalg.norm(axis),
                                   atol=1e-12)
    np.testing.assert_array_equal(Pose.from_axis([0, 0, 0], [0, 0, 2]).rotation, np.eye(3))
    rng = np.random.default_rng(5)
    tilts = [np.arccos(Pose.random(rng, [0, 0, 0], 0.4).rotation[2, 2]) for _ in range(300)]
    assert max(tilts) <= 0.4 + 1e-12 and max(tilts) > 0.3
    upright = Pose.random(np.random.default_rng(1), [0, 0, 0])
    np.testing.assert_allclose(upright.rotation[:, 2], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("eps", [1e-300, 1e-9, 1.5e-6, 3e-6, 7e-6, 1e-3])
@pytest.mark.parametrize("up", [1.0, -1.0])
def test_pose_from_axis_near_vertical_stays_a_rotation(eps, up):
    # Axes a hair away from straight down once gave a non-orthonormal matrix (ValueError).
    axis = np.array([eps, -0.5 * eps, up])
    rot = Pose.from_axis([0, 0, 0], axis).rotation
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(rot[:, 2], axis / np.linalg.norm(axis), atol=1e-14)
    # Minimal rotation: the rotation axis is horizontal (perpendicular to z and to axis).
    angle = math.acos(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    assert angle == pytest.approx(math.acos(np.clip(axis[2] / np.linalg.norm(axis), -1, 1)),
                                  abs=1e-7)


def test_pose_equality_hash_and_read_only():
    a = Pose.from_axis([1, 2, 3], [0, 1, 1])
    b = Pose.from_axis([1, 2, 3], [0, 1, 1])
    assert a == b and hash(a) == hash(b) and a != Pose.identity()
    assert Cylinder(1, 2, a) == Cylinder(1, 2, b) and Cylinder(1, 2, a) != Cylinder(1, 3, a)
    assert hash(Cylinder(1, 2, a)) == hash(Cylinder(1, 2, b))
    assert Pose([0.0, 0, 0], np.eye(3)) == Pose([-0.0, 0, 0], np.eye(3))
    assert hash(Pose([0.0, 0, 0], np.eye(3))) == hash(Pose([-0.0, 0, 0], np.eye(3)))
    with pytest.raises(ValueError):
        a.position[0] = 5.0
    src = np.array([1.0, 2.0, 3.0])
    p = Pose(src, np.eye(3))
    src[0] = 9.0
    assert p.position[0] == 1.0


# ------------------------------------------------------------------ properties / misc
def test_geometry_properties():
    pose = Pose.from_axis([1, 1, 0], [1, 0, 0])
    cyl, cone, box = Cylinder(2, 6, pose), Cone(3, 4, pose), Box(2, 4, 6, pose)
    for prim in (cyl, cone, box):
        np.testing.assert_allclose(prim.axis, [1, 0, 0], atol=1e-12)
        np.testing.assert_allclose(prim.base_center, [1, 1, 0])
        np.testing.assert_allclose(prim.top_center, [1 + prim.height, 1, 0], atol=1e-12)
    assert cone.centroid()[0] == pytest.approx(2.0)
    assert cyl.half_extent_at(3.0) == 2.0
    assert cone.half_extent_at(2.0) == pytest.approx(1.5) and cone.half_extent_at(4.0) == 0.0
    np.testing.assert_array_equal(box.half_extent_at(1.0), [1.0, 2.0])
    assert box.height == 6.0 and box.kind is Shape.BOX and cone.kind is Shape.CONE
    with pytest.raises(ValueError, match="h must be in"):
        cone.half_extent_at(4.5)


def test_collides_with_margin():
    cyl = Cylinder(2.0, 4.0)
    pts = np.array([[2.5, 0, 2], [1, 0, 2], [3.5, 0, 2]])
    np.testing.assert_array_equal(cyl.collides(pts), [False, True, False])
    np.testing.assert_array_equal(cyl.collides(pts, margin=1.0), [True, True, False])
    assert cyl.collides([2.5, 0, 2], margin=0.6) is True
    with pytest.raises(ValueError, match="margin"):
        cyl.collides(pts, margin=-1.0)


@pytest.mark.parametrize("kind", SHAPES)
def test_primitive_dict_round_trip_exact(kind):
    prim = _primitive(7, kind)
    again = primitive_from_dict(json.loads(json.dumps(prim.to_dict())))
    assert again == prim and type(again) is type(prim)
    assert prim.to_dict()["kind"] == kind.value


# --------------------------------------------------------------------------- scenes
def test_scene_random_deterministic_and_non_overlapping():
    for seed in range(20):
        scene = Scene.random(seed, n=4, max_tilt_rad=0.5)
        assert scene == Scene.random(seed, n=4, max_tilt_rad=0.5)
        prims = scene.primitives
        assert len(prims) == 4
        for i in range(4):
            assert abs(prims[i].base_center[2]) < 1e-12
            for j in range(i):
                d = np.linalg.norm(prims[i].centroid() - prims[j].centroid())
                assert d >= prims[i].bounding_radius + prims[j].bounding_radius + 6.0
    assert Scene.random(0) != Scene.random(1)
    assert Scene.random(0, n=0).primitives == ()


def test_scene_random_tilt_bounded():
    scene = Scene.random(2, n=4, max_tilt_rad=0.3)
    tilts = [math.acos(min(1.0, p.axis[2])) for p in scene.primitives]
    assert max(tilts) <= 0.3 + 1e-12 and max(tilts) > 0.0
    assert all(abs(p.axis[2] - 1.0) < 1e-12 for p in Scene.random(2, n=4).primitives)


def test_scene_random_respects_kinds_and_sizes():
    scene = Scene.random(3, n=3, kinds=["box", Shape.CONE, "cylinder"])
    assert [p.kind for p in scene.primitives] == [Shape.BOX, Shape.CONE, Shape.CYLINDER]
    for p in Scene.random(4, n=4, kinds=[Shape.CYLINDER] * 4).primitives:
        assert 1.0 <= p.radius <= 4.0 and 3.0 <= p.height <= 10.0
        np.testing.assert_allclose(p.axis, [0, 0, 1], atol=1e-12)
    with pytest.raises(ValueError, match="kinds"):
        Scene.random(0, n=3, kinds=["box"])
    with pytest.raises(ValueError, match="unknown shape"):
        Scene.random(0, n=1, kinds=["sphere"])
    with pytest.raises(ValueError, match="could not place"):
        Scene.random(0, n=10, extent_m=5.0)


def test_scene_json_round_trip_exact():
    scene = Scene.random(9, n=3, max_tilt_rad=1.0)
    text = scene.to_json()
    again = Scene.from_json(text)
    assert again == scene and again.to_json() == text
    for a, b in zip(again.primitives, scene.primitives, strict=True):
        np.testing.assert_array_equal(a.pose.rotation, b.pose.rotation)
    with pytest.raises(ValueError, match="format"):
        Scene.from_json(text.replace("autocomplete3d.scene", "other"))
    with pytest.raises(ValueError, match="not valid JSON"):
        Scene.from_json("{")


def test_scene_distance_nearest_and_collides():
    a = Cylinder(1.0, 5.0, Pose.from_axis([0, 0, 0], [0, 0, 1]))
    b = Box(2.0, 2.0, 6.0, Pose.from_axis([10, 0, 0], [0, 0, 1]))
    scene = Scene((a, b))
    pts = np.array([[3, 0, 3], [8, 0, 3], [5, 0, 3], [20, 0, 0.2], [0, 0, 2]])
    dist, idx = scene.nearest(pts)
    np.testing.assert_allclose(dist, [2.0, 1.0, 4.0, 9.0, -1.0])
    np.testing.assert_array_equal(idx, [0, 1, 0, 1, 0])
    np.testing.assert_allclose(scene.signed_distance(pts), dist)
    np.testing.assert_array_equal(scene.collides(pts), [False, False, False, False, True])
    # The ground counts for collisions: 0.2 m up is within a 1.5 m margin.
    np.testing.assert_array_equal(scene.collides(pts, margin=1.5),
                                  [False, True, False, True, True])
    assert scene.collides([20, 0, -0.1]) is True
    empty = Scene(())
    assert empty.signed_distance([0, 0, 1]) == math.inf
    assert empty.nearest([[0, 0, 1]])[1].tolist() == [-1]


# ------------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Cylinder(0.0, 1.0), "radius"),
        (lambda: Cylinder(1.0, -2.0), "height"),
        (lambda: Cone(float("nan"), 1.0), "base_radius"),
        (lambda: Box(1.0, 1.0, 0.0), "size_z"),
        (lambda: Box(1.0, "a", 1.0), "size_y"),
        (lambda: Cylinder(1.0, 1.0, pose="up"), "pose"),
        (lambda: Pose([0, 0], np.eye(3)), "position"),
        (lambda: Pose([0, 0, np.nan], np.eye(3)), "position"),
        (lambda: Pose([0, 0, 0], 2 * np.eye(3)), "orthonormal"),
        (lambda: Pose([0, 0, 0], np.diag([1.0, 1.0, -1.0])), "proper rotation"),
        (lambda: Pose([0, 0, 0], np.full((3, 3), np.nan)), "rotation"),
        (lambda: Pose.from_axis([0, 0, 0], [0, 0, 0]), "axis"),
        (lambda: Pose.random(np.random.default_rng(0), [0, 0, 0], -0.1), "max_tilt_rad"),
        (lambda: Scene.random(0, n=-1), "n must be"),
        (lambda: Scene.random(0, extent_m=0.0), "extent_m"),
        (lambda: Scene((Cylinder(1, 1), "box")), r"primitives\[1\]"),
        (lambda: Scene((), ground_z=np.inf), "ground_z"),
        (lambda: primitive_from_dict({"kind": "cone", "pose": Pose.identity().to_dict()}),
         "base_radius"),
        (lambda: primitive_from_dict({"kind": "torus", "pose": {}}), "unknown shape"),
    ],
)
def test_validation_errors(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize(
    "points, match",
    [([1.0, 2.0], "shape"), (np.zeros((4, 2)), "shape"), ([[0, 0, np.nan]], "NaN"),
     ([[0, 0, np.inf]], "NaN"), ("abc", "numeric")],
)
def test_bad_points_rejected(points, match):
    cone = Cone(1.0, 2.0)
    for fn in (cone.signed_distance, cone.closest_point, cone.collides,
               Scene((cone,)).collides, Pose.identity().world_from_local):
        with pytest.raises(ValueError, match=match):
            fn(points)


@FAST
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from(SHAPES),
    dims=st.lists(st.floats(0.01, 100.0), min_size=3, max_size=3),
)
def test_closest_point_consistent_for_extreme_proportions(seed, kind, dims):
    rng = np.random.default_rng(seed)
    pose = Pose.random(rng, rng.uniform(-10, 10, size=3), max_tilt_rad=math.pi)
    if kind is Shape.BOX:
        prim = Box(*dims, pose=pose)
    else:
        prim = (Cylinder if kind is Shape.CYLINDER else Cone)(dims[0], dims[1], pose)
    pts = _points_around(prim, rng, 100)
    sd = prim.signed_distance(pts)
    c = prim.closest_point(pts)
    tol = 1e-9 * max(dims)
    np.testing.assert_allclose(prim.signed_distance(c), 0.0, atol=tol)
    np.testing.assert_allclose(np.linalg.norm(pts - c, axis=1), np.abs(sd), atol=tol)
