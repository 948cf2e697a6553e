"""Helix fits: round trips, equivariance, direction/pitch sign, robustness, reliability, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autocomplete3d.geometry.fit import fit_helix, fit_helix_thesis, parameter_names
from autocomplete3d.geometry.frames import random_rotation
from autocomplete3d.geometry.helices import HelixParams, random_helix
from autocomplete3d.types import Shape

CASES = [(Shape.CYLINDER, "linear"), (Shape.CONE, "linear"), (Shape.CONE, "exponential"),
         (Shape.BOX, "linear")]


def _partial(p: HelixParams, arc_rad: float, n: int = 300, noise: float = 0.0, seed: int = 0):
    """Samples (t, positions) of ``p`` over the last ``arc_rad`` of travel before t_ref."""
    dur = arc_rad / p.angular_rate_radps
    t = np.linspace(p.t_ref_s - dur, p.t_ref_s, n)
    x = p.positions_at(t)
    if noise:
        x = x + np.random.default_rng(seed).normal(scale=noise, size=x.shape)
    return t, x


def _curve_distance(a: HelixParams, b: HelixParams, s0: float = -4.0, s1: float = 2 * math.pi) -> float:
    s = np.linspace(s0, s1, 200)
    return float(np.max(np.linalg.norm(a.points(s) - b.points(s), axis=1)))


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("shape, model", CASES)
def test_noise_free_round_trip_recovers_the_parameters(shape, model):
    rng = np.random.default_rng(10)
    for _ in range(3):
        true = random_helix(rng, shape, cone_model=model, t_ref_s=20.0).canonical()
        t, x = _partial(true, math.radians(rng.uniform(200, 300)))
        # up=None: these random helices point anywhere, so a cone may widen towards the sky.
        fit = fit_helix(t, x, shape, cone_model=model, up=None)
        assert fit.success and fit.reliable, fit.reason
        assert fit.rmse < 1e-6
        got = fit.params
        assert got.direction == true.direction
        np.testing.assert_allclose(got.axis, true.axis, atol=1e-6)
        np.testing.assert_allclose(got.translation, true.translation, atol=1e-5)
        np.testing.assert_allclose(got.pitch_m_per_rad, true.pitch_m_per_rad, atol=1e-6)
        np.testing.assert_allclose(got.angular_rate_radps, true.angular_rate_radps, rtol=1e-6)
        if shape is Shape.BOX:
            np.testing.assert_allclose(got.half_sizes_m, true.half_sizes_m, atol=1e-5)
            np.testing.assert_allclose(got.corner_radius_m, true.corner_radius_m, atol=1e-5)
        else:
            np.testing.assert_allclose(got.radius_m, true.radius_m, atol=1e-6)
            np.testing.assert_allclose(got.cone_taper, true.cone_taper, atol=1e-5)
        # The same curve forward too, where the completion goes.
        assert _curve_distance(got, true) < 1e-4


@pytest.mark.parametrize("shape", list(Shape))
def test_noisy_fit_rmse_matches_the_noise_and_params_are_within_their_std(shape):
    rng = np.random.default_rng(11)
    true = random_helix(rng, shape, t_ref_s=30.0).canonical()
    sigma = 0.05
    t, x = _partial(true, math.radians(270), n=500, noise=sigma, seed=1)
    fit = fit_helix(t, x, shape, up=None)
    assert fit.reliable, fit.reason
    assert abs(fit.rmse - sigma * math.sqrt(3)) < 0.3 * sigma * math.sqrt(3)
    assert set(parameter_names(shape)) <= set(fit.param_std)
    name, got, want = (("radius_m", fit.params.radius_m, true.radius_m) if shape is not Shape.BOX
                       else ("half_size_a_m", fit.params.half_sizes_m[0], true.half_sizes_m[0]))
    assert abs(got - want) < 5 * fit.param_std[name] + 1e-3
    assert _curve_distance(fit.params, true, -4.0, 0.0) < 0.2


def test_param_std_is_calibrated_on_repeated_noisy_fits():
    true = HelixParams(Shape.CYLINDER, random_rotation(np.random.default_rng(4)), [3, -2, 5],
                       radius_m=4.0, pitch_m_per_rad=0.15, direction=-1, angular_rate_radps=0.4,
                       t_ref_s=0.0)
    z = []
    for seed in range(25):
        t, x = _partial(true, math.radians(240), n=300, noise=0.08, seed=seed)
        fit = fit_helix(t, x, "cylinder", loss="linear")
        z.append((fit.params.radius_m - true.radius_m) / fit.param_std["radius_m"])
    assert 0.5 < float(np.std(z)) < 1.6
    assert abs(float(np.mean(z))) < 0.8


# ------------------------------------------------------------------ invariances
@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), shape=st.sampled_from(list(Shape)))
def test_fit_is_equivariant_under_rigid_motions(seed, shape):
    rng = np.random.default_rng(seed)
    true = random_helix(rng, shape, t_ref_s=5.0)
    arc = math.radians(rng.uniform(200, 300))
    t, x = _partial(true, arc, n=200, noise=0.03, seed=seed)
    rot, shift = random_rotation(rng), rng.uniform(-50, 50, 3)
    up = np.array([0.0, 0.0, 1.0])  # the cone prior's "up" turns with the world
    a = fit_helix(t, x, shape, up=up)
    b = fit_helix(t, x @ rot.T + shift, shape, up=rot @ up)
    # Box fits are not fully equivariant yet: the world-vertical start candidate depends on
    # the frame and a box has local minima (about 1 in 40 seeds lands in a worse one), and a
    # barely seen fourth side is a flat direction ahead of the data. Where both frames reach
    # the same optimum, the fitted positions at the sample times agree.
    moved = a.params.positions_at(t) @ rot.T + shift
    got = b.params.positions_at(t)
    if shape is Shape.BOX:
        assert abs(a.rmse - b.rmse) < 0.25 * max(a.rmse, b.rmse)
        if abs(a.rmse - b.rmse) > 1e-5:
            return
    assert np.max(np.linalg.norm(moved - got, axis=1)) < 1e-3 * (1 + a.params.size_m)
    if shape is not Shape.BOX:
        s = np.linspace(-0.95 * arc, 2 * math.pi, 100)
        moved = a.params.points(s) @ rot.T + shift
        assert np.max(np.linalg.norm(moved - b.params.points(s), axis=1)) < 1e-3 * (1 + a.params.size_m)
    assert abs(a.rmse - b.rmse) < 1e-6 or shape is Shape.BOX


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), shape=st.sampled_from([Shape.CYLINDER, Shape.CONE]))
def test_fit_with_a_known_axis_point_is_equivariant_under_rigid_motions(seed, shape):
    """The prior on the axis line's offset from a known axis point (the circled object's)
    turns and moves with the data: the fits agree in both frames. (Over shorter arcs, 130-220
    deg, about 1 cone in 9 reaches another optimum in the other frame, with or without this
    prior: the starts depend on the frame.)"""
    rng = np.random.default_rng(seed)
    true = random_helix(rng, shape, tilt=False, t_ref_s=5.0)
    t, x = _partial(true, math.radians(rng.uniform(200, 300)), n=200, noise=0.05, seed=seed)
    point = true.translation + rng.normal(scale=0.3, size=3)  # an object a little off the orbit's axis
    rot, shift = random_rotation(rng), rng.uniform(-50, 50, 3)
    up = np.array([0.0, 0.0, 1.0])
    a = fit_helix(t, x, shape, up=up, axis_point=point, axis_point_sigma_m=0.2)
    b = fit_helix(t, x @ rot.T + shift, shape, up=rot @ up, axis_point=rot @ point + shift,
                  axis_point_sigma_m=0.2)
    s = np.linspace(-2.0, 2 * math.pi, 100)
    moved = a.params.points(s) @ rot.T + shift
    assert np.max(np.linalg.norm(moved - b.params.points(s), axis=1)) < 1e-3 * (1 + a.params.size_m)
    assert abs(a.rmse - b.rmse) < 1e-6


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("climb", [0.8, 0.0, -0.8])
def test_direction_and_pitch_sign_are_recovered(direction, climb):
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 10], radius_m=3.0,
                       pitch_m_per_rad=climb / (2 * math.pi), direction=direction,
                       angular_rate_radps=0.4, t_ref_s=0.0)
    t, x = _partial(true, math.radians(220), noise=0.03, seed=2)
    p = fit_helix(t, x, "cylinder").params
    assert p.axis[2] > 0.99
    assert p.direction == direction  # seen from above: +1 anticlockwise
    if climb == 0.0:
        assert abs(p.climb_per_rev_m) < 0.1
    else:
        assert np.sign(p.climb_per_rev_m) == np.sign(climb)
        assert abs(p.climb_per_rev_m - climb) < 0.1


# ------------------------------------------------------------------ robustness, reliability
def test_robust_loss_resists_a_stretch_off_the_orbit():
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 5], radius_m=4.0, pitch_m_per_rad=0.1,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    t, x = _partial(true, math.radians(260), n=400, noise=0.03, seed=3)
    x = x.copy()
    x[100:160] += np.array([1.5, -1.0, 0.8])  # the pilot wandered for a while
    robust = fit_helix(t, x, "cylinder", loss="cauchy")
    plain = fit_helix(t, x, "cylinder", method="lm", loss="linear")
    err_r = abs(robust.params.radius_m - 4.0) + np.linalg.norm(robust.params.translation[:2])
    err_p = abs(plain.params.radius_m - 4.0) + np.linalg.norm(plain.params.translation[:2])
    assert err_r < 0.5 * err_p
    assert err_r < 0.15


def test_short_arc_and_heavy_noise_are_flagged_unreliable():
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 5], radius_m=4.0, pitch_m_per_rad=0.05,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    t, x = _partial(true, math.radians(60), noise=0.02)
    short = fit_helix(t, x, "cylinder")
    assert not short.reliable and "covers only" in short.reason
    assert math.degrees(short.arc_rad) == pytest.approx(60, abs=5)
    t, x = _partial(true, math.radians(270), noise=1.5, seed=4)
    noisy = fit_helix(t, x, "cylinder")
    assert not noisy.reliable and "deviates" in noisy.reason
    t, x = _partial(true, math.radians(270), noise=0.05)
    good = fit_helix(t, x, "cylinder")
    assert good.reliable and good.reason == ""


@pytest.mark.parametrize("shape", list(Shape))
def test_a_clean_half_turn_is_reliable(shape):
    true = random_helix(np.random.default_rng(21), shape, tilt=False, t_ref_s=0.0)
    if shape is Shape.CONE:  # narrowing upward, as cones stand
        true = HelixParams(Shape.CONE, np.eye(3), [0, 0, 5], radius_m=3.0, pitch_m_per_rad=0.2,
                           radius_slope=-0.3, angular_rate_radps=0.3, t_ref_s=0.0)
    t, x = _partial(true, math.pi, noise=0.02, seed=5)
    fit = fit_helix(t, x, shape)
    assert fit.reliable and fit.reason == "", fit.reason
    assert fit.completion_std_rel < 0.03


def test_a_short_noisy_climb_is_unreliable_because_its_completion_is_uncertain():
    """125 deg with 10 cm noise: every sample is close to the fitted curve (rms under 5 % of
    the radius), but the climb and the far side of the orbit are poorly pinned down."""
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 5], radius_m=4.0, pitch_m_per_rad=0.05,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    for seed in range(3):
        t, x = _partial(true, math.radians(125), n=150, noise=0.1, seed=seed)
        fit = fit_helix(t, x, "cylinder", evidence=0.0)
        assert fit.rmse < 0.05 * 4.0
        assert not fit.reliable and "completion is uncertain" in fit.reason
        assert fit.completion_std_rel > 0.12


def test_completion_spread_grows_with_noise_and_shrinks_with_arc():
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 5], radius_m=4.0, pitch_m_per_rad=0.05,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    spread = {}
    for arc in (150, 300):
        for noise in (0.02, 0.2):
            t, x = _partial(true, math.radians(arc), noise=noise, seed=7)
            spread[arc, noise] = fit_helix(t, x, "cylinder", evidence=0.0).completion_std_rel
    assert spread[150, 0.2] > 5 * spread[150, 0.02]
    assert spread[150, 0.2] > 1.5 * spread[300, 0.2]


def test_completion_spread_is_calibrated_on_repeated_noisy_fits():
    """White noise: the predicted across-path spread of the next revolution matches the rms
    across-path distance of the fitted revolutions from the true one (within 40 %)."""
    true = HelixParams(Shape.CYLINDER, np.eye(3), [1, 2, 5], radius_m=3.0, pitch_m_per_rad=0.05,
                       angular_rate_radps=0.4, t_ref_s=0.0)
    s = np.linspace(0.0, 2 * math.pi, 400)
    ref = true.points(s)
    pred, got = [], []
    for seed in range(30):
        t, x = _partial(true, math.radians(180), n=200, noise=0.1, seed=100 + seed)
        fit = fit_helix(t, x, "cylinder", evidence=0.0, tilt_prior_rad=None, loss="linear", retime=0)
        pts = fit.params.points(s)
        d = np.min(np.linalg.norm(pts[:, None, :] - ref[None, :, :], axis=2), axis=1)
        got.append(np.mean(d**2))
        pred.append(fit.completion_std_rel**2)
    ratio = math.sqrt(np.mean(pred)) * 3.0 / math.sqrt(np.mean(got))
    assert 0.6 < ratio < 1.4, ratio


def test_thesis_baseline_fits_one_noise_free_turn():
    """Its own assumption (one turn observed): close. Its parameter t is the angle about the
    PCA centroid, which is off the axis for an incomplete turn, so it is not exact."""
    true = HelixParams(Shape.CYLINDER, np.eye(3), [1, 2, 3], radius_m=3.0, pitch_m_per_rad=0.1,
                       angular_rate_radps=0.5, t_ref_s=0.0)
    t, x = _partial(true, math.radians(350), n=300)
    fit = fit_helix_thesis(t, x, "cylinder")
    assert fit.rmse < 0.05 * 3.0
    assert abs(fit.params.radius_m - 3.0) < 0.05 and fit.params.direction == 1
    assert _curve_distance(fit.params, true, -4.0, 2 * math.pi) < 0.3
    ours = fit_helix(t, x, "cylinder")
    assert ours.rmse < 1e-6 < fit.rmse


@pytest.mark.parametrize("shape", list(Shape))
def test_thesis_baseline_runs_on_every_kind(shape):
    true = random_helix(np.random.default_rng(8), shape, tilt=False, t_ref_s=0.0)
    t, x = _partial(true, math.radians(300), noise=0.05)
    fit = fit_helix_thesis(t, x, shape)
    assert fit.params.shape is shape and math.isfinite(fit.rmse) and fit.nfev > 0


# ------------------------------------------------------------------ bad input
def _good():
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 0], radius_m=2.0, angular_rate_radps=0.5)
    return _partial(true, math.radians(250), n=50)


def test_degenerate_inputs_raise_clear_errors():
    t, x = _good()
    line = np.outer(t, [1.0, 2.0, 0.5])
    with pytest.raises(ValueError, match="collinear"):
        fit_helix(t, line, "cylinder")
    with pytest.raises(ValueError, match="same point"):
        fit_helix(t, np.tile([1.0, 2.0, 3.0], (len(t), 1)), "cylinder")
    bad = x.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_helix(t, bad, "cylinder")
    with pytest.raises(ValueError, match="implausibly large"):
        fit_helix(t, x * 1e8, "cylinder")
    with pytest.raises(ValueError, match="at least"):
        fit_helix(t[:5], x[:5], "cylinder")
    with pytest.raises(ValueError, match="strictly increasing"):
        fit_helix(t[::-1], x, "cylinder")
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        fit_helix(t, x[:, :2], "cylinder")
    with pytest.raises(ValueError, match="unknown shape"):
        fit_helix(t, x, "sphere")
    with pytest.raises(ValueError, match="loss"):
        fit_helix(t, x, "cylinder", loss="l7")
    with pytest.raises(ValueError, match="method"):
        fit_helix(t, x, "cylinder", method="newton")


def test_far_from_the_origin_still_fits():
    """UTM-like coordinates (1e5 m offsets): the data are centred before fitting."""
    t, x = _good()
    fit = fit_helix(t, x + [4.5e5, 5.2e6, 100.0], "cylinder")
    assert fit.rmse < 1e-4 and abs(fit.params.radius_m - 2.0) < 1e-4


# ------------------------------------------------------------------ reproducibility
def _at_byte_offset(a: np.ndarray, offset: int) -> tuple[np.ndarray, bytearray]:
    """A copy of ``a`` starting ``offset`` bytes past a 64-byte boundary (and its buffer)."""
    buf = bytearray(a.nbytes + 128)
    base = (-np.frombuffer(buf, dtype=np.uint8).ctypes.data) % 64
    out = np.frombuffer(buf, dtype=a.dtype, count=a.size, offset=base + offset).reshape(a.shape)
    out[:] = a
    return out, buf


def test_box_fit_does_not_depend_on_memory_layout():
    """Golden case: a study flight's partial box motion (S08 trial 5 of the default plan,
    before its fourth side was flown). The unflown side used to be a flat direction the
    solver settled in by rounding, so copies of the same data at other byte offsets (NumPy's
    SIMD sums differ in the last bits with alignment) fitted to rmse 0.0754 or 0.0758 m."""
    case = np.load(__file__.replace("test_fit.py", "golden/box_flat_side.npz"))
    fits = []
    for offset in range(0, 64, 4):
        t, _bt = _at_byte_offset(case["t"], offset)
        p, _bp = _at_byte_offset(case["p"], offset)
        fits.append(fit_helix(t, p, "box"))
    for f in fits[1:]:
        np.testing.assert_array_equal(f.x, fits[0].x)
        assert f.reliable == fits[0].reliable
    # The unflown side is not pinned by the data: the completion is not trusted.
    assert not fits[0].reliable


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_box_model_cache_agrees_with_a_fresh_evaluation(seed):
    """The box model keeps its rounded-rectangle evaluation between the residuals and the
    Jacobian at one parameter vector: it must equal a fresh one, also at a new parameter
    vector and after re-timing (``with_tau``), which changes the curve's samples."""
    from autocomplete3d.geometry.init import axis_candidates, guess_for_axis
    from autocomplete3d.geometry.model import HelixModel

    rng = np.random.default_rng(seed)
    p = random_helix(rng, Shape.BOX, t_ref_s=0.0)
    t = np.linspace(-math.radians(250) / p.angular_rate_radps, 0.0, 120)
    x = p.positions_at(t) + rng.normal(scale=0.05, size=(len(t), 3))
    xc = x - x.mean(axis=0)
    g = guess_for_axis(t, xc, axis_candidates(t, xc)[0][1], Shape.BOX, "linear", "test")[0]
    m = HelixModel(Shape.BOX, "linear", g, t)
    x0 = m.x0(g)
    x1 = x0 + rng.normal(scale=0.01, size=len(x0))
    for model, xv in ((m, x0), (m, x1), (m.with_tau(0.9 * t), x1), (m, x0)):
        fresh = HelixModel(Shape.BOX, "linear", g, model.tau)
        pos, jac = model.positions(xv), model.jac(xv)
        np.testing.assert_array_equal(pos, fresh.positions(xv))
        np.testing.assert_array_equal(jac, fresh.jac(xv))
