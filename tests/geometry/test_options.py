"""FitOptions: validation naming the bad field, stored values, and fit_helix's two spellings."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autocomplete3d.geometry import FitOptions, ReliabilityConfig, fit_helix
from autocomplete3d.geometry.helices import random_helix
from autocomplete3d.types import Shape


def _motion(shape: Shape, seed: int = 0):
    rng = np.random.default_rng(seed)
    p = random_helix(rng, shape, t_ref_s=0.0)
    t = np.linspace(-math.radians(240) / p.angular_rate_radps, 0.0, 150)
    return t, p.positions_at(t) + rng.normal(scale=0.05, size=(len(t), 3))


@pytest.mark.parametrize("field, value", [
    ("method", "bfgs"), ("loss", "l2"), ("cone_model", "quadratic"), ("n_starts", 0),
    ("n_starts", 2.5), ("n_starts", True), ("cone_slope_evidence", -1.0),
    ("cone_slope_evidence", math.nan), ("cone_slope_prior", 3.0), ("cone_slope_prior", "x"),
    ("config", {"min_arc_rad": 1.0}), ("up", (0.0, 0.0, 0.0)), ("up", (1.0, 2.0)),
    ("up", "abc"), ("up", (0.0, math.inf, 1.0)), ("tilt_prior_rad", 0.0),
    ("tilt_prior_rad", -0.1), ("max_points", 7), ("retime", -1), ("evidence", math.nan),
    ("evidence", -2.0),
])
def test_a_bad_field_is_a_value_error_naming_it(field, value):
    with pytest.raises(ValueError, match=field):
        FitOptions(**{field: value})


@pytest.mark.parametrize("kw, match", [
    (dict(axis_point=(0.0, 0.0, 0.0)), "together"),
    (dict(axis_point_sigma_m=0.1), "together"),
    (dict(axis_point=(0.0, math.nan, 0.0), axis_point_sigma_m=0.1), "axis_point must"),
    (dict(axis_point="xyz", axis_point_sigma_m=0.1), "axis_point must"),
    (dict(axis_point=(0.0, 0.0, 0.0), axis_point_sigma_m=0.1, up=None), "needs up"),
    (dict(axis_point=(0.0, 0.0, 0.0), axis_point_sigma_m=True), "axis_point_sigma_m"),
    (dict(axis_point=(0.0, 0.0, 0.0), axis_point_sigma_m=-0.1), "axis_point_sigma_m"),
])
def test_the_known_axis_needs_a_point_a_sigma_and_up(kw, match):
    with pytest.raises(ValueError, match=match):
        FitOptions(**kw)


def test_values_are_stored_normalised_and_compare_by_value():
    o = FitOptions(up=np.array([0.0, 0.0, 2.0]), axis_point=np.array([1.0, 2.0, 3.0]),
                   axis_point_sigma_m=np.float32(0.5), n_starts=np.int64(2), config=None)
    assert o.up == (0.0, 0.0, 1.0) and o.axis_point == (1.0, 2.0, 3.0)
    assert type(o.axis_point_sigma_m) is float and type(o.n_starts) is int
    assert o.config == ReliabilityConfig()
    assert o == FitOptions(up=(0, 0, 1), axis_point=(1, 2, 3), axis_point_sigma_m=0.5, n_starts=2)
    assert hash(o) == hash(dataclasses.replace(o))
    np.testing.assert_array_equal(o.up_vector, [0.0, 0.0, 1.0])
    assert FitOptions(up=None).tilt_sigma_rad is None and FitOptions().tilt_sigma_rad > 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.loss = "linear"  # type: ignore[misc]


@pytest.mark.parametrize("shape", list(Shape))
def test_options_and_keywords_give_the_same_fit(shape):
    """``fit_helix(options=FitOptions(...))`` is the keyword call, bit for bit; keywords given
    beside ``options`` override its fields."""
    t, x = _motion(shape, seed=3)
    kw = dict(loss="huber", tilt_prior_rad=0.1, retime=2, max_points=80)
    a = fit_helix(t, x, shape, **kw)
    b = fit_helix(t, x, shape, options=FitOptions(**kw))
    c = fit_helix(t, x, shape, options=FitOptions(loss="linear", retime=2, max_points=80),
                  loss="huber", tilt_prior_rad=0.1)
    for other in (b, c):
        assert other.x.tobytes() == a.x.tobytes() and other.cost == a.cost
        assert other.completion_std_rel == a.completion_std_rel or (
            math.isnan(a.completion_std_rel) and math.isnan(other.completion_std_rel))
    assert fit_helix(t, x, shape, loss="linear").x.tobytes() != a.x.tobytes()


def test_fit_helix_rejects_bad_options_before_looking_at_the_motion():
    t, x = _motion(Shape.CYLINDER)
    with pytest.raises(ValueError, match="method"):
        fit_helix(t[:3], x[:3], "cylinder", method="x")
    with pytest.raises(TypeError, match="no_such_option"):
        fit_helix(t, x, "cylinder", no_such_option=1)
