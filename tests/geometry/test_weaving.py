"""Fits of weaving pilots: the climb prior, the spread over the rest of the orbit and the
wander gate of :class:`ReliabilityConfig`."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.geometry.fit import FitOptions, ReliabilityConfig, fit_helix
from autocomplete3d.geometry.helices import HelixParams
from autocomplete3d.geometry.reliability import rest_of_orbit_rev, spread_over
from autocomplete3d.types import Shape


def _weaving(arc_deg: float, wander_m: float, period_s: float = 1.0, climb: float = 0.0,
             seed: int = 0, radius_m: float = 3.0):
    """A cylinder orbit flown with a wander that is constant over each correction period
    (``period_s``): the samples of one period are not independent."""
    true = HelixParams(Shape.CYLINDER, np.eye(3), [0, 0, 5], radius_m=radius_m,
                       pitch_m_per_rad=climb, angular_rate_radps=0.3, t_ref_s=0.0)
    dur = math.radians(arc_deg) / 0.3
    t = np.linspace(-dur, 0.0, int(dur * 20))
    rng = np.random.default_rng(seed)
    k = np.floor((t - t[0]) / period_s).astype(int)
    kicks = rng.normal(scale=wander_m, size=(k[-1] + 1, 3))
    # Smoothed between periods, as a vehicle would.
    x = true.positions_at(t) + kicks[k]
    return true, t, x


def test_climb_prior_is_validated():
    with pytest.raises(ValueError, match="climb_prior_m_per_rad"):
        FitOptions(climb_prior_m_per_rad=0.0)
    with pytest.raises(ValueError, match="climb_prior_m_per_rad"):
        FitOptions(climb_prior_m_per_rad=math.nan)
    assert FitOptions(climb_prior_m_per_rad=1).climb_prior_m_per_rad == 1.0


def test_climb_prior_shrinks_a_weak_climb_and_keeps_a_plain_one():
    _, t, x = _weaving(200, 0.3, climb=0.1, seed=3)
    free = fit_helix(t, x, "cylinder", evidence=0.0)
    tight = fit_helix(t, x, "cylinder", evidence=0.0, climb_prior_m_per_rad=0.01)
    assert abs(tight.params.pitch_m_per_rad) < 0.5 * abs(free.params.pitch_m_per_rad)
    _, t, x = _weaving(250, 0.02, climb=0.4, seed=3)
    kept = fit_helix(t, x, "cylinder", evidence=0.0, climb_prior_m_per_rad=0.3)
    assert abs(kept.params.pitch_m_per_rad) == pytest.approx(0.4, rel=0.05)


def test_climb_prior_leaves_a_cone_alone():
    true = HelixParams(Shape.CONE, np.eye(3), [0, 0, 5], radius_m=3.0, pitch_m_per_rad=0.3,
                       radius_slope=-0.3, angular_rate_radps=0.3, t_ref_s=0.0)
    t = np.linspace(-math.radians(250) / 0.3, 0.0, 300)
    x = true.positions_at(t) + np.random.default_rng(1).normal(scale=0.05, size=(300, 3))
    a = fit_helix(t, x, "cone")
    b = fit_helix(t, x, "cone", climb_prior_m_per_rad=0.01)
    assert np.array_equal(a.x, b.x)


def test_spread_over_the_rest_of_the_orbit_grows_with_it():
    """With the climb free (not held) the completion strays the more the farther it goes."""
    _, t, x = _weaving(200, 0.2, seed=1)
    fit = fit_helix(t, x, "cylinder", evidence=0.0)
    prof = fit.completion_std_profile_rel
    assert prof.shape == (48,) and np.all(np.isfinite(prof))
    assert spread_over(prof, 1.0) == pytest.approx(fit.completion_std_rel, rel=1e-9)
    assert fit.completion_std_rel_over(1.0) == fit.completion_std_rel
    parts = [fit.completion_std_rel_over(r) for r in (0.2, 0.5, 1.0)]
    assert parts[0] < parts[1] < parts[2]
    assert spread_over(np.full(48, math.inf), 0.5) == math.inf


def test_rest_of_orbit():
    cfg = ReliabilityConfig()
    assert rest_of_orbit_rev(math.pi, cfg) == pytest.approx(0.5)
    assert rest_of_orbit_rev(1.9 * math.pi, cfg) == pytest.approx(0.2)
    assert rest_of_orbit_rev(0.0, ReliabilityConfig(orbit_rev=3.0)) == 1.0


def test_wander_gate_is_validated():
    with pytest.raises(ValueError, match="wander_gate"):
        ReliabilityConfig(wander_gate=1)
    with pytest.raises(ValueError, match="wander_spread_ratio"):
        ReliabilityConfig(wander_spread_ratio=-1.0)
    assert ReliabilityConfig(wander_gate=np.bool_(True)).wander_gate is True


def test_wander_gate_offers_a_pinned_weaving_orbit_the_fixed_thresholds_refuse():
    """Wander of 8 % of the radius over 300 deg: far over the 5 % residual a fixed gate
    allows, yet the completion strays less than the pilot does."""
    true, t, x = _weaving(300, 0.25, seed=2)
    plain = fit_helix(t, x, "cylinder")
    assert not plain.reliable and "deviates" in plain.reason
    gate = ReliabilityConfig(wander_gate=True)
    fit = fit_helix(t, x, "cylinder", config=gate)
    assert fit.reliable and fit.reason == "", fit.reason
    assert np.array_equal(fit.x, plain.x)  # the gate only judges
    assert fit.completion_std_rel_over(rest_of_orbit_rev(fit.arc_rad, gate)) <= (
        gate.wander_spread_ratio * fit.rmse / fit.params.size_m)
    assert fit.params.radius_m == pytest.approx(true.radius_m, rel=0.08)


def test_wander_gate_refuses_too_short_or_too_wild_an_orbit():
    gate = ReliabilityConfig(wander_gate=True)
    _, t, x = _weaving(160, 0.25, seed=2)
    short = fit_helix(t, x, "cylinder", config=gate)
    assert not short.reliable and "pinned only after 220 deg" in short.reason
    assert "nor for a weaving pilot" in short.reason
    _, t, x = _weaving(300, 1.5, seed=2)
    wild = fit_helix(t, x, "cylinder", config=gate)
    assert not wild.reliable and "weaves" in wild.reason


def test_wander_gate_keeps_what_the_fixed_thresholds_offer():
    _, t, x = _weaving(250, 0.02, seed=4)
    assert fit_helix(t, x, "cylinder").reliable
    assert fit_helix(t, x, "cylinder", config=ReliabilityConfig(wander_gate=True)).reliable
