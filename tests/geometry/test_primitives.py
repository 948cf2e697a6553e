"""The obstacle primitives' layer below the pipeline and the frame helpers it uses.

The primitives' distances are tested in ``tests/sim/test_world.py`` (through the re-exports
the simulator's world keeps); here: that both names are one class, and the helpers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import autocomplete3d.sim.world as world
from autocomplete3d.geometry import primitives
from autocomplete3d.geometry.frames import (
    check_rotation,
    check_vector3,
    rot_z,
    rotation_from_euler,
    wrap_angle,
)


def test_the_simulators_world_re_exports_the_same_classes():
    for name in ("Pose", "Cylinder", "Cone", "Box", "Primitive", "primitive_from_dict"):
        assert getattr(world, name) is getattr(primitives, name)
    c = world.Cylinder(1.0, 2.0, world.Pose.identity())
    assert isinstance(c, primitives.Cylinder)
    assert primitives.primitive_from_dict(c.to_dict()) == c
    assert world.Scene((primitives.Box(1.0, 1.0, 1.0),)).primitives[0].kind.value == "box"


def test_rot_z_is_the_yaw_rotation():
    for a in (-3.0, -0.4, 0.0, 1.2, 7.0):
        r = rot_z(a)
        check_rotation(r)
        np.testing.assert_allclose(r, rotation_from_euler(a, 0.0, 0.0), atol=1e-15)
        np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [math.cos(a), math.sin(a), 0.0])


@pytest.mark.parametrize("a", [-math.pi, -1.0, 0.0, 1e-20, 3.0, math.nextafter(math.pi, 0.0)])
def test_wrap_angle_leaves_an_angle_in_range_as_it_is(a):
    assert wrap_angle(a) == a


@pytest.mark.parametrize("a, expected", [(math.pi, -math.pi), (3 * math.pi, -math.pi),
                                         (2 * math.pi + 0.5, 0.5), (-4.0, 2 * math.pi - 4.0),
                                         (-7 * math.pi - 0.25, math.pi - 0.25)])
def test_wrap_angle_brings_any_angle_to_minus_pi_pi(a, expected):
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert w == pytest.approx(expected, abs=1e-12)
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-12)


def test_check_vector3_copies_and_names_the_bad_value():
    src = [1.0, 2.0, 3.0]
    v = check_vector3(src, "position")
    assert v.dtype == float and v.shape == (3,) and v.flags.writeable
    a = np.zeros(3)
    assert check_vector3(a) is not a
    with pytest.raises(ValueError, match=r"position must have shape \(3,\)"):
        check_vector3([1.0, 2.0], "position")
    with pytest.raises(ValueError, match="wind_mps contains NaN"):
        check_vector3([0.0, np.nan, 0.0], "wind_mps")
    with pytest.raises(ValueError, match="axis must be a numeric vector"):
        check_vector3("up", "axis")
