"""Axis channels: shapes, invariance to what varies between pilots, cone vs cylinder."""

from __future__ import annotations

import numpy as np
import pytest

from autocomplete3d.classify.axis import axis_channels, path_from_velocity
from autocomplete3d.classify.features import FeatureConfig, features, stretch_time


def orbit(radius=3.0, shrink=0.0, climb_per_rev=1.5, turns=1.1, rate_hz=40.0, speed=0.8,
          tilt_rad=0.0, wobble=0.0, phase=0.0):  # fmt: skip
    """Velocity commands of a helix round a vertical (or tilted) axis whose radius changes
    by ``shrink`` of its start value per revolution (a cone when nonzero); positions are
    differentiated numerically, as a pilot's commands would drive the vehicle."""
    n = int(turns * 2 * np.pi * radius / speed * rate_hz)
    th = np.linspace(0.0, 2 * np.pi * turns, n)
    r = radius * (1.0 - shrink * th / (2 * np.pi)) + wobble * np.sin(3 * th + phase)
    p = np.column_stack([r * np.cos(th), r * np.sin(th), climb_per_rev * th / (2 * np.pi)])
    if tilt_rad:
        c, s = np.cos(tilt_rad), np.sin(tilt_rad)
        p = p @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T
    return np.gradient(p, 1.0 / rate_hz, axis=0)


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_shapes_and_padding():
    u = np.stack([orbit()[:200], orbit(shrink=0.3)[:200]])
    out = axis_channels(u, np.array([200, 120]))
    assert out.shape == (2, 200, 2) and out.dtype == float
    assert np.all(out[1, 120:] == 0.0)
    assert np.all(np.isfinite(out))
    x = features([orbit(), orbit(shrink=0.3)[:500]], FeatureConfig(channels="axis"))
    assert x.shape == (2, 200, 8) and x.dtype == np.float32
    # the path is the running sum of the velocities and stops at the padding
    p = path_from_velocity(u, np.array([200, 120]))
    np.testing.assert_allclose(p[1, 150], p[1, 119])


def test_degenerate_motions_give_zeros_not_nan():
    u = np.zeros((3, 50, 3))
    u[1, :, 2] = 1.0  # straight up: no horizontal extent
    out = axis_channels(u, np.array([50, 50, 0]))
    assert np.all(out == 0.0)


@pytest.mark.parametrize("resampling", ["interpolate", "paa"])
def test_invariant_to_yaw_speed_and_mirror(resampling):
    cfg = FeatureConfig(channels="axis", resampling=resampling)
    v = orbit(shrink=0.3)
    ref = features(v, cfg)[0, :, 6:]
    for other in (v @ rot_z(2.1).T, v * np.array([1.0, -1.0, 1.0]), v * 3.7):
        np.testing.assert_allclose(features(other, cfg)[0, :, 6:], ref, atol=1e-4)


def test_nearly_invariant_to_sample_rate():
    cfg = FeatureConfig(channels="axis")
    v = orbit(shrink=0.3, rate_hz=40.0)
    a, b = features([v, stretch_time(v, 0.3)], cfg)[:, :, 6:]
    assert np.max(np.abs(a - b)) < 0.02


def _trend(ch):
    """Change of the relative distance per orbit radius of height (slope of d vs z)."""
    return np.polyfit(ch[:, 1], ch[:, 0], 1)[0]


@pytest.mark.parametrize("turns", [1.0, 1.25])
def test_cone_and_cylinder_golden(turns):
    """Over a revolution the distance from the fitted axis is flat round a cylinder,
    upright or tilted by 20 deg, with or without a standoff wobble, and shrinks with height
    round a climbing cone. (Over half a revolution a circle with a shifted centre fits a
    cone's spiral arc as well: this channel then carries little evidence.)"""
    cfg = FeatureConfig(channels="axis")
    cyl = [orbit(turns=turns), orbit(turns=turns, tilt_rad=np.radians(20.0)),
           orbit(turns=turns, wobble=0.1)]  # fmt: skip
    cones = [orbit(turns=turns, shrink=0.3), orbit(turns=turns, shrink=0.2, climb_per_rev=3.0)]
    x = features(cyl + cones, cfg)[:, :, 6:]
    for ch in x[:3]:
        assert np.max(np.abs(ch[:, 0])) < 0.13
        assert abs(_trend(ch)) < 0.13
    np.testing.assert_allclose(x[0, :, 0], 0.0, atol=1e-3)  # an exact helix: exactly flat
    assert np.ptp(x[3, :, 0]) > 0.2 and _trend(x[3]) < -0.25  # the golden case
    assert np.ptp(x[4, :, 0]) > 0.1 and _trend(x[4]) < -0.11  # a shallow, steep-climb cone
    # descending round a cone the orbit widens: the same slope sign against height
    down = features(orbit(turns=turns, shrink=-0.3, climb_per_rev=-1.5), cfg)[0, :, 6:]
    assert _trend(down) < -0.2 and down[-1, 1] < 0


def test_level_orbit_is_a_plain_circle_fit():
    ch = features(orbit(climb_per_rev=0.0, wobble=0.05), FeatureConfig(channels="axis"))[0]
    assert np.max(np.abs(ch[:, 7])) < 1e-6
    assert np.max(np.abs(ch[:, 6])) < 0.05
