"""Safety: clearance from known and estimated obstacles, floor, geofence; adjust or refuse."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.geometry.helices import HelixParams
from autocomplete3d.metrics import smoothness_rad
from autocomplete3d.safety import (
    Geofence,
    SafetyChecker,
    SafetyConfig,
    SafetyStatus,
    estimated_obstacle,
)
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Scene
from autocomplete3d.types import Shape

R_VEH = 0.3


def ring(radius, centre=(0.0, 0.0), z=3.0, n=400, revs=1.0, climb=0.0):
    s = np.linspace(0.0, 2 * math.pi * revs, n)
    return np.column_stack([centre[0] + radius * np.cos(s), centre[1] + radius * np.sin(s),
                            z + climb * s / (2 * math.pi)])


@pytest.fixture
def scene():
    return Scene((Cylinder(2.0, 8.0), Box(2.0, 2.0, 5.0, Pose([15.0, 0.0, 0.0], np.eye(3)))))


def test_a_completion_at_the_standoff_is_safe(scene):
    chk = SafetyChecker(R_VEH, scene)
    rep = chk.check(ring(4.0), target=0)
    assert rep.status is SafetyStatus.SAFE and rep.ok and not rep.adjusted
    assert rep.min_clearance_m == pytest.approx(2.0 - R_VEH, abs=1e-6)
    np.testing.assert_array_equal(rep.positions, ring(4.0))
    assert chk.target_index(ring(4.0)) == 0


def test_a_completion_that_clips_the_obstacle_is_adjusted_smoothly(scene):
    """A fit off-centre by 1.6 m passes 0.4 m from the surface: pushed out, not kinked."""
    path = ring(4.0, centre=(1.6, 0.0))
    chk = SafetyChecker(R_VEH, scene)
    before = chk.clearance(path).min()
    assert before < 0.5 - 1e-3
    rep = chk.check(path, target=0)
    assert rep.status is SafetyStatus.ADJUSTED and rep.ok
    assert rep.clearance_before_m == pytest.approx(before)
    assert rep.min_clearance_m >= 0.5 - 1e-3
    assert chk.clearance(rep.positions).min() >= 0.5 - 1e-3
    assert 0.0 < rep.max_adjustment_m <= 1.5
    assert "cylinder" in rep.obstacle and "moved" in rep.reason
    # No kinks: at most a few degrees between consecutive segments, and barely more turning.
    d = np.diff(rep.positions, axis=0)
    cos = np.einsum("ij,ij->i", d[:-1], d[1:]) / (
        np.linalg.norm(d[:-1], axis=1) * np.linalg.norm(d[1:], axis=1))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 6.0
    assert smoothness_rad(rep.positions) < 1.3 * smoothness_rad(path)


def test_a_completion_through_the_obstacle_is_not_offered(scene):
    path = ring(4.0, centre=(4.5, 0.0))  # straight through the cylinder
    rep = SafetyChecker(R_VEH, scene).check(path, target=0)
    assert rep.status is SafetyStatus.TOO_CLOSE and not rep.ok
    assert "not offered" in rep.reason and "the cylinder" in rep.reason
    np.testing.assert_array_equal(rep.positions, path)


def test_a_completion_entering_the_solid_is_refused_not_pushed_out(scene):
    """1.5 m off-centre a ring dips 0.5 m into the cylinder: a push of about 1.3 m would fit
    within max_adjust_m, but a path through the obstacle means the fit is wrong there."""
    path = ring(4.0, centre=(2.5, 0.0))
    rep = SafetyChecker(R_VEH, scene).check(path, target=0)
    assert rep.status is SafetyStatus.TOO_CLOSE and not rep.ok
    assert "0.50 m into the cylinder" in rep.reason and "fit is wrong" in rep.reason
    np.testing.assert_array_equal(rep.positions, path)


def test_other_known_obstacles_count_too(scene):
    path = ring(4.0, centre=(10.0, 0.0))  # passes through the box at x = 14..16
    rep = SafetyChecker(R_VEH, scene).check(path, target=0)
    assert not rep.ok and "a nearby box" in rep.reason


def test_altitude_floor_raise_or_refuse():
    chk = SafetyChecker(R_VEH, None, SafetyConfig(altitude_floor_m=0.5))
    low = ring(4.0, z=1.0, climb=-1.0)  # ends at 0 m
    rep = chk.check(low)
    assert rep.status is SafetyStatus.ADJUSTED
    assert rep.positions[:, 2].min() >= 0.5 - 1e-6
    assert "floor" in rep.reason
    deep = ring(4.0, z=1.0, climb=-4.0)
    rep = chk.check(deep)
    assert rep.status is SafetyStatus.BELOW_FLOOR and not rep.ok


def test_geofence():
    fence = Geofence(lower=[-5, -5, 0], upper=[5, 5, 10])
    chk = SafetyChecker(R_VEH, None, SafetyConfig(geofence=fence))
    assert chk.check(ring(4.0)).ok
    rep = chk.check(ring(4.0, centre=(2.0, 0.0)))
    assert rep.status is SafetyStatus.OUTSIDE_GEOFENCE and "outside" in rep.reason


def _helix(shape, **kw):
    base = dict(shape=shape, rotation=np.eye(3), translation=[0.0, 0.0, 2.0],
                pitch_m_per_rad=0.2, angular_rate_radps=0.2)
    base.update(kw)
    return HelixParams(**base)


def test_estimated_obstacle_holds_the_true_one():
    """Orbits 2 m off a primitive: the estimate (1 m inside the helix) contains the true
    surface at the orbit's heights, so clearance to it is conservative."""
    cyl = Cylinder(2.0, 8.0)
    est = estimated_obstacle(_helix(Shape.CYLINDER, radius_m=4.0), (0.0, 2 * math.pi))
    assert isinstance(est, Cylinder) and est.radius == pytest.approx(3.0)
    surface = ring(2.0, z=3.0)
    assert np.all(est.signed_distance(surface) < 0.0)
    assert np.all(cyl.signed_distance(ring(3.0, z=3.0)) > 0.0)

    box_helix = _helix(Shape.BOX, half_sizes_m=(3.0, 4.0), corner_radius_m=2.0)
    est = estimated_obstacle(box_helix, (0.0, 2 * math.pi))
    assert isinstance(est, Box)
    # Sides moved in by rc (1 - 1/sqrt 2) + d / sqrt 2 = 1.29 m so the rounded corners of the
    # path keep d = 1 m from the box's corners too (a box 1 m inside the sides would come
    # within rc - sqrt 2 (rc - d) = 0.59 m of them).
    side = 2.0 * (1.0 - math.sqrt(0.5)) + math.sqrt(0.5)
    assert (est.size_x, est.size_y) == pytest.approx((2 * (3.0 - side), 2 * (4.0 - side)))
    gaps = est.signed_distance(box_helix.points(np.linspace(0, 2 * math.pi, 2000)))
    assert gaps.min() == pytest.approx(1.0, abs=0.01)
    sharp = Box(4.0, 6.0, 12.0, est.pose)
    assert sharp.signed_distance(box_helix.points(np.linspace(0, 2 * math.pi, 2000))).min() \
        == pytest.approx(2.0 - math.sqrt(2.0), abs=0.01)

    # Cone: radius 4 at s = 0 shrinking by 0.8 m per metre climbed (0.2 m/rad).
    cone_helix = _helix(Shape.CONE, radius_m=4.0, radius_slope=-0.8)
    est = estimated_obstacle(cone_helix, (0.0, 2 * math.pi))
    assert isinstance(est, Cone)
    pts = cone_helix.points(np.linspace(0, 2 * math.pi, 50))
    gaps = est.signed_distance(pts)
    assert np.all(gaps > 0.6) and np.all(gaps < 1.05)
    assert estimated_obstacle(_helix(Shape.CYLINDER, radius_m=0.9), (0.0, 6.0)) is None


def test_unknown_obstacle_checked_against_the_estimate():
    """No scene: a completion cutting 1.5 m inside its own fit's radius is refused."""
    params = _helix(Shape.CYLINDER, radius_m=4.0, pitch_m_per_rad=0.0)
    est = estimated_obstacle(params, (0.0, 2 * math.pi))
    chk = SafetyChecker(R_VEH, None)
    ok = chk.check(params.points(np.linspace(0, 2 * math.pi, 300)), estimate=est)
    assert ok.status is SafetyStatus.SAFE
    assert ok.min_clearance_m == pytest.approx(1.0 - R_VEH, abs=1e-6)
    bad = ring(4.0, centre=(3.0, 0.0), z=2.0)
    rep = chk.check(bad, estimate=est)
    assert not rep.ok and "the estimated cylinder" in rep.reason


def test_monitor_in_flight(scene):
    chk = SafetyChecker(R_VEH, scene)
    gap, why = chk.monitor([4.0, 0.0, 3.0], [0.0, 0.8, 0.0])
    assert gap == pytest.approx(1.7) and why is None
    gap, why = chk.monitor([2.4, 0.0, 3.0], [0.0, 0.0, 0.0])
    assert why is not None and "now" in why
    gap, why = chk.monitor([3.0, 0.0, 3.0], [-1.0, 0.0, 0.0])
    assert gap > 0.5 and why is not None and "within" in why
    _, why = chk.monitor([4.0, 0.0, 0.1], [0.0, 0.0, 0.0])
    assert why is not None and "floor" in why


def test_validation_names_the_bad_value():
    with pytest.raises(ValueError, match="min_clearance_m"):
        SafetyConfig(min_clearance_m=0.0)
    with pytest.raises(ValueError, match="abort_clearance_m"):
        SafetyConfig(abort_clearance_m=2.0)
    with pytest.raises(ValueError, match="upper"):
        Geofence(lower=[0, 0, 0], upper=[1, -1, 1])
    with pytest.raises(ValueError, match="vehicle_radius_m"):
        SafetyChecker(-1.0)
    with pytest.raises(ValueError, match="at least 2"):
        SafetyChecker(R_VEH).check(np.zeros((1, 3)))
