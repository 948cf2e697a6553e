"""Fits of wandering pilots: re-timing, evidence for climb and taper, cone prior, thinning,
and golden simulated flights per class."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.geometry.fit import (
    CONE_SLOPE_PRIOR,
    correlation_length,
    fit_helix,
    subsample_by_arc_length,
)
from autocomplete3d.geometry.helices import HelixParams
from autocomplete3d.types import Shape


def _wander(rng: np.random.Generator, n: int, dt: float, tau_s: float, std: float) -> np.ndarray:
    """Ornstein-Uhlenbeck samples (n,) with correlation time ``tau_s`` and stationary ``std``."""
    a = math.exp(-dt / tau_s)
    out = np.empty(n)
    out[0] = rng.normal(scale=std)
    e = rng.normal(scale=std * math.sqrt(1 - a * a), size=n)
    for i in range(1, n):
        out[i] = a * out[i - 1] + e[i]
    return out


def _pilot_like(climb_per_rev: float, seed: int, radius_drift: float = 0.0, n: int = 600,
                speed_wander: float = 0.15, wander_m: float = 0.12):
    """A vertical-axis orbit (r = 4 m, centre (1, 2)) flown with wandering speed, standoff
    and height; ``radius_drift`` (m per m climbed) fakes a taper the pilot did not mean."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-25.0, 0.0, n)
    dt = float(t[1] - t[0])
    rate = 0.4 * (1 + _wander(rng, n, dt, 5.0, speed_wander))
    s = np.cumsum(rate) * dt
    s -= s[-1]
    h = climb_per_rev * s / (2 * math.pi) + _wander(rng, n, dt, 5.0, wander_m)
    r = 4.0 + _wander(rng, n, dt, 5.0, wander_m) + radius_drift * h
    x = np.stack([1 + r * np.cos(s), 2 + r * np.sin(s), 6 + h], axis=1)
    return t, x + rng.normal(scale=0.02, size=x.shape)


def test_retiming_removes_speed_wander_from_the_geometry():
    errs = {0: [], 1: []}
    for seed in range(4):
        t, x = _pilot_like(0.0, seed, speed_wander=0.3, wander_m=0.02)
        for k in errs:
            p = fit_helix(t, x, "cylinder", retime=k, evidence=0.0).params
            errs[k].append(abs(p.radius_m - 4.0) + float(np.hypot(*(p.translation[:2] - [1, 2]))))
    assert np.mean(errs[1]) < 0.7 * np.mean(errs[0])  # measured: about 0.53


def test_a_level_orbit_with_height_wander_is_held_level():
    held, err, err_free = 0, [], []
    for seed in range(10):  # a 2-sigma test: about 1 in 20 level orbits keeps a drift
        t, x = _pilot_like(0.0, seed)
        p = fit_helix(t, x, "cylinder").params
        held += p.pitch_m_per_rad == 0.0
        err.append(abs(p.climb_per_rev_m))
        err_free.append(abs(fit_helix(t, x, "cylinder", evidence=0.0).params.climb_per_rev_m))
    assert held >= 5  # the test is optimistic on short records (see the report)
    assert np.mean(err) < 0.7 * np.mean(err_free)  # measured: about 0.51


@pytest.mark.parametrize("climb", [1.5, -1.5])
def test_a_clear_climb_is_kept(climb):
    t, x = _pilot_like(climb, 5)
    p = fit_helix(t, x, "cylinder").params
    assert abs(p.climb_per_rev_m - climb) < 0.35


def _world_slope(p: HelixParams) -> float:
    """A cone's ``dr/dz`` with z up (the fit's slope is along the helix's own +z)."""
    return p.radius_slope * float(np.sign(p.rotation[2, 2]))


def test_a_cone_does_not_widen_upwards_unless_told_the_world_has_no_up():
    t, x = _pilot_like(1.5, 7, radius_drift=0.5)  # radius grows as it climbs: pilot drift
    held = fit_helix(t, x, "cone")
    assert _world_slope(held.params) == pytest.approx(CONE_SLOPE_PRIOR)  # a cone's, narrowing
    free = fit_helix(t, x, "cone", up=None)
    assert free.params.radius_slope > 0.2


@pytest.mark.parametrize("climb", [0.8, -0.8])
def test_a_cone_slope_lost_in_the_wander_takes_the_prior_and_keeps_the_climb(climb):
    """Over 200 deg a slow climb changes the radius by less than the standoff wander: the
    slope is held at a cone's typical one (not 0, a cylinder), and the climb stays where the
    fit with the slope free put it instead of being dragged by the radius trend."""
    held = 0
    for seed in range(4):
        t, x = _pilot_like(climb, 60 + seed, wander_m=0.15, radius_drift=-0.35)
        sel = t >= -9.0  # about 200 deg
        p = fit_helix(t[sel], x[sel], "cone").params
        if _world_slope(p) == pytest.approx(CONE_SLOPE_PRIOR):
            held += 1
            free = fit_helix(t[sel], x[sel], "cone", evidence=0.0).params
            assert p.climb_per_rev_m == pytest.approx(free.climb_per_rev_m, abs=0.02)
    assert held >= 2  # measured: 3 of 4 for either climb


def test_a_cone_slope_must_stand_out_more_than_a_climb_to_be_kept():
    """A slope a little out of the wander (2-6 se) is held at the typical cone's; a clearer
    one is kept. With the climb's 2 se test (``cone_slope_evidence=2``) more are kept."""
    kept = {2.0: 0, None: 0}
    for seed in range(8):
        t, x = _pilot_like(1.5, 80 + seed, wander_m=0.15, radius_drift=-0.5)
        sel = t >= -14.0
        for ev in kept:
            kw = {} if ev is None else dict(cone_slope_evidence=ev)
            k = _world_slope(fit_helix(t[sel], x[sel], "cone", **kw).params)
            kept[ev] += k != pytest.approx(CONE_SLOPE_PRIOR)
    assert 1 <= kept[None] < kept[2.0]  # measured: 4 of 8 against 8 of 8


def test_cone_slope_evidence_must_be_a_non_negative_number():
    t, x = _pilot_like(1.0, 0, n=100)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="cone_slope_evidence"):
            fit_helix(t, x, "cone", cone_slope_evidence=bad)


def test_a_clear_taper_is_kept():
    t, x = _pilot_like(2.0, 8, radius_drift=-0.6)  # narrows as it climbs, like a cone
    p = fit_helix(t, x, "cone").params
    assert -0.9 < p.radius_slope < -0.3


def test_a_cone_keeps_a_slow_climb_that_a_cylinder_holds_level():
    """A cone's class says it climbs (a level orbit round a cone is a circle), so its pitch
    is not put to the evidence test, which holds the same wandering slow climb level in some
    cylinder fits; the cone's climb beats holding it level on average."""
    cone_err, cone_held, cyl_held = [], 0, 0
    for seed in range(8):
        t, x = _pilot_like(0.8, 20 + seed, wander_m=0.15, radius_drift=-0.3)
        sel = t >= -12.0
        cone = fit_helix(t[sel], x[sel], "cone").params
        cone_err.append(abs(cone.climb_per_rev_m - 0.8))
        cone_held += cone.pitch_m_per_rad == 0.0
        cyl_held += fit_helix(t[sel], x[sel], "cylinder").params.pitch_m_per_rad == 0.0
    assert cyl_held >= 2 and cone_held == 0
    assert np.mean(cone_err) < 0.8 * 0.8  # measured: 0.51; holding it level errs by 0.8


def test_a_level_cone_fit_does_not_take_an_absurd_slope():
    """A cone's pitch is free, so on a level motion it can go to ~0 while the slope k of
    r + k p s grows without bound (k p stays finite): slopes past MAX_CONE_SLOPE are held."""
    import autocomplete3d.geometry.fit as fit_mod

    slopes = [fit_helix(*_pilot_like(0.0, 40 + seed, wander_m=0.15), "cone").params.radius_slope
              for seed in range(3)]
    assert all(abs(k) <= fit_mod.MAX_CONE_SLOPE for k in slopes)
    # measured: -6.0 without the bound; held, it takes a cone's typical slope
    assert _world_slope(fit_helix(*_pilot_like(0.0, 40, wander_m=0.15), "cone").params) \
        == pytest.approx(CONE_SLOPE_PRIOR)


def test_up_must_be_a_vector():
    t, x = _pilot_like(0.0, 0, n=100)
    with pytest.raises(ValueError, match="up"):
        fit_helix(t, x, "cone", up=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="max_points"):
        fit_helix(t, x, "cone", max_points=3)


def test_correlation_length_of_white_and_wandering_noise():
    rng = np.random.default_rng(0)
    white = rng.normal(size=(4000, 3))
    assert correlation_length(white) < 1.5
    dt, tau = 0.05, 2.0  # OU: integrated autocorrelation 2 tau / dt = 80 samples
    ou = np.stack([_wander(rng, 20000, dt, tau, 1.0) for _ in range(3)], axis=1)
    assert 40 < correlation_length(ou) < 120


def test_long_motions_are_thinned_by_arc_length_and_fit_alike():
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 3], radius_m=3.0, pitch_m_per_rad=0.1,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    t = -np.geomspace(1e-3, 15.0, 1000)[::-1]  # uneven sampling: dense at the end
    x = true.positions_at(t) + np.random.default_rng(1).normal(scale=0.03, size=(1000, 3))
    idx = subsample_by_arc_length(x, 300)
    assert len(idx) <= 300 and idx[0] == 0 and idx[-1] == 999 and np.all(np.diff(idx) > 0)
    gaps = np.linalg.norm(np.diff(x[idx], axis=0), axis=1)
    assert np.median(gaps) < 3 * 2 * math.pi * 3.0 * 0.72 / 300
    thin = fit_helix(t, x, "cylinder")
    full = fit_helix(t, x, "cylinder", max_points=1000)
    assert len(thin.residual_m) == 1000
    assert abs(thin.params.radius_m - full.params.radius_m) < 0.02
    assert abs(thin.params.radius_m - 3.0) < 0.03


# ------------------------------------------------------------------ golden simulated flights
@pytest.mark.parametrize("shape", list(Shape))
def test_golden_simulated_flight(shape):
    """A fixed seeded pilot flight per class, cut after 250 deg: the fit's size, climb and
    axis stay near the intended orbit's (tolerances from the pilot's wander)."""
    from autocomplete3d.sim.orbits import random_task
    from autocomplete3d.sim.pilots import PilotParams
    from autocomplete3d.sim.runner import fly
    from autocomplete3d.sim.world import random_primitive

    rng = np.random.default_rng(123)
    prim = random_primitive(rng, shape, [0.0, 0.0, 0.0], max_tilt_rad=0.1)
    task = random_task(rng, prim, revolutions=1.0)
    f = fly(task, PilotParams.preset("skilled"), seed=7)
    i = int(np.searchsorted(f.orbit_angle, math.radians(250)))
    fit = fit_helix(f.t[: i + 1], f.position[: i + 1], shape)
    assert fit.reliable, fit.reason
    p = fit.params
    loc = prim.pose.local_from_world(task.intended_path(np.linspace(0, 2 * math.pi, 400)))
    size = float(np.mean(np.hypot(loc[:, 0], loc[:, 1])))
    if shape is Shape.BOX:
        size = 0.5 * float(np.ptp(loc[:, 0]) + np.ptp(loc[:, 1])) / 2
    assert abs(p.size_m - size) < 0.15 * size
    assert abs(abs(p.climb_per_rev_m) - task.climb_per_rev_m) < 0.5
    assert abs(float(p.axis @ prim.pose.rotation[:, 2])) > math.cos(math.radians(8))
    centre = prim.pose.world_from_local(np.array([[0.0, 0.0, 0.0]]))[0]
    off = p.translation - centre
    assert np.linalg.norm(off - (off @ p.axis) * p.axis) < 0.15 * size


def test_tilt_prior_keeps_a_wandering_level_orbit_upright():
    """Over a partial turn a tilted axis and a climb look alike; the prior on the tilt from
    ``up`` (weighted against the pilot's wander) pulls a level orbit's axis towards vertical,
    the more the narrower it is (the default's effect on flights is in bench_fit.py)."""
    tilt = {0.03: [], 0.15: [], None: []}
    for seed in range(6):
        t, x = _pilot_like(0.0, seed, wander_m=0.25)
        sel = t >= -10.0  # about 230 deg
        for prior in tilt:
            p = fit_helix(t[sel], x[sel], "cylinder", tilt_prior_rad=prior).params
            tilt[prior].append(math.degrees(math.acos(min(1.0, abs(float(p.axis[2]))))))
    assert np.mean(tilt[0.03]) < np.mean(tilt[0.15]) <= np.mean(tilt[None])
    assert np.mean(tilt[0.03]) < 0.5 * np.mean(tilt[None])


def test_tilt_prior_does_not_bias_a_clean_tilted_orbit():
    rot = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(0.5), -math.sin(0.5)],
                    [0.0, math.sin(0.5), math.cos(0.5)]])  # 29 deg from vertical
    true = HelixParams(Shape.CYLINDER, rot, [0, 0, 5], radius_m=3.0, pitch_m_per_rad=0.1,
                       angular_rate_radps=0.3, t_ref_s=0.0)
    t = np.linspace(-math.radians(220) / 0.3, 0.0, 300)
    x = true.positions_at(t) + np.random.default_rng(2).normal(scale=0.01, size=(300, 3))
    p = fit_helix(t, x, "cylinder").params
    assert abs(float(p.axis @ true.axis)) > math.cos(math.radians(1.0))
    with pytest.raises(ValueError, match="tilt_prior_rad"):
        fit_helix(t, x, "cylinder", tilt_prior_rad=-1.0)


def test_a_known_axis_point_pins_the_centre_of_a_short_wandering_arc():
    """About 140 deg flown with a 0.25 m standoff wander: the free fit's centre strays (the
    wander bends the arc), the prior on the axis line's offset from the object's axis (a
    pilot circles the object) holds it, the more the narrower the prior."""
    err = {None: [], 0.1: [], 0.01: []}
    for seed in range(8):
        t, x = _pilot_like(0.0, seed, wander_m=0.25)
        sel = t >= -6.0
        for sigma in err:
            kw = {} if sigma is None else dict(axis_point=[1.0, 2.0, 0.0], axis_point_sigma_m=sigma)
            p = fit_helix(t[sel], x[sel], "cylinder", **kw).params
            err[sigma].append(float(np.hypot(*(p.translation[:2] - [1, 2]))))
    # measured: free mean 0.41 m (0.08-1.02), sigma 0.1 m 0.12 (0.02-0.26), 0.01 m under 0.02
    assert np.mean(err[0.1]) < 0.5 * np.mean(err[None])
    assert max(err[0.01]) < 0.05 < np.mean(err[None])


def test_a_known_axis_point_is_checked():
    t, x = _pilot_like(0.0, 0)
    ok = dict(axis_point=[1.0, 2.0, 0.0], axis_point_sigma_m=0.1)
    for bad, match in (
        (dict(axis_point=[1.0, 2.0, 0.0]), "both or neither"),
        (dict(axis_point_sigma_m=0.1), "both or neither"),
        (dict(ok, axis_point=[1.0, 2.0]), "axis_point must be"),
        (dict(ok, axis_point=[1.0, math.nan, 0.0]), "axis_point must be"),
        (dict(ok, axis_point="centre"), "axis_point must be"),
        (dict(ok, axis_point_sigma_m=0.0), "axis_point_sigma_m"),
        (dict(ok, axis_point_sigma_m=math.inf), "axis_point_sigma_m"),
        (dict(ok, axis_point_sigma_m=True), "axis_point_sigma_m"),
        (dict(ok, up=None), "needs up"),
    ):
        with pytest.raises(ValueError, match=match):
            fit_helix(t, x, "cylinder", **bad)
