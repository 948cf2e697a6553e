"""Where the orbit begins: crafted flights with known orbit starts, streaming equals arrays,
bad input, invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autocomplete3d.segment import (
    NO_ORBIT,
    LazyOrbitTrack,
    OrbitSegmenter,
    SegmentConfig,
    Source,
    orbit_span,
    orbit_span_from_positions,
    orbit_track,
)

RATE_HZ = 30.0
SPEED = 1.0  # m/s, on the orbit and the transits


# ------------------------------------------------------------------ crafted flights
def _rounded_rectangle(a: float, b: float, rc: float) -> np.ndarray:
    """Closed rounded rectangle (half sizes a, b, corner radius rc), anticlockwise from (a, 0)."""
    arcs = []
    for cx, cy, a0 in ((a - rc, b - rc, 0.0), (rc - a, b - rc, 0.5), (rc - a, rc - b, 1.0),
                       (a - rc, rc - b, 1.5)):
        th = math.pi * np.linspace(a0, a0 + 0.5, 60)
        arcs.append(np.column_stack([cx + rc * np.cos(th), cy + rc * np.sin(th)]))
    return np.vstack([[[a, 0.0]], *arcs, [[a, 0.0]]])


def _orbit_xy(kind: str, arc: np.ndarray, size) -> np.ndarray:
    """Points at arc lengths ``arc`` along an orbit round the origin, anticlockwise from +x."""
    if kind != "box":
        return np.column_stack([size * np.cos(arc / size), size * np.sin(arc / size)])
    poly = _rounded_rectangle(*size)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    u = np.mod(arc, s[-1])
    return np.column_stack([np.interp(u, s, poly[:, 0]), np.interp(u, s, poly[:, 1])])


def _polyline(points, dt: float, speed: float = SPEED) -> np.ndarray:
    """Samples (k, 3) flying ``points`` at ``speed``, the last point left out."""
    points = np.asarray(points, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    q = np.arange(int(s[-1] / speed / dt)) * speed * dt
    return np.column_stack([np.interp(q, s, points[:, j]) for j in range(3)])


def flight(kind="circle", size=3.0, sweep_deg=360.0, approach=(), climb_mps=0.0,
           cone_rate_mps=0.0, z0=5.0):
    """``(t, v, p, start)``: an orbit round the origin (a circle of radius ``size``, a cone
    whose radius changes by ``cone_rate_mps``, or a box ``size = (a, b, corner)``) after the
    ``approach`` legs, flown backwards from the orbit's first sample ``start``:
    ``("hover", s)``, ``("climb", dz)``, ``("straight", m, bearing_deg)`` (from a point ``m``
    away, the bearing measured from the outward radius), ``("curve", m, bearing_deg, bend)``,
    ``("centre",)`` (a take-off at the centre and the leg out)."""
    dt = 1.0 / RATE_HZ
    dense = np.linspace(0.0, 300.0, 300001)
    xy = _orbit_xy(kind, dense, size)
    ang = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    length = float(np.interp(math.radians(sweep_deg), ang - ang[0], dense))
    n = int(length / SPEED / dt) + 1
    oxy = _orbit_xy(kind, np.arange(n) * SPEED * dt, size)
    if kind == "cone":
        oxy *= (1.0 + cone_rate_mps * np.arange(n) * dt / size)[:, None]
    orbit = np.column_stack([oxy, z0 + climb_mps * np.arange(n) * dt])
    legs, here = [], orbit[0]
    for leg in reversed(approach):
        if leg[0] == "hover":
            seg = np.tile(here, (int(leg[1] / dt), 1))
        elif leg[0] == "climb":
            seg = _polyline([here - [0.0, 0.0, leg[1]], here], dt, 0.8)
        elif leg[0] in ("straight", "curve"):
            out = np.array([here[0], here[1], 0.0]) / math.hypot(here[0], here[1])
            b = math.radians(leg[2])
            u = np.array([out[0] * math.cos(b) - out[1] * math.sin(b),
                          out[0] * math.sin(b) + out[1] * math.cos(b), 0.0])
            far = here + u * leg[1]
            if leg[0] == "straight":
                seg = _polyline([far, here], dt)
            else:
                ctrl = here + u * leg[1] / 2 + np.array([-u[1], u[0], 0.0]) * leg[3] * leg[1]
                w = np.linspace(0.0, 1.0, 400)[:, None]
                seg = _polyline((1 - w) ** 2 * far + 2 * w * (1 - w) * ctrl + w * w * here, dt)
        elif leg[0] == "centre":
            foot = np.array([0.0, 0.0, 0.0])
            seg = np.vstack([_polyline([foot, [0.0, 0.0, here[2]]], dt, 0.8),
                             _polyline([[0.0, 0.0, here[2]], here], dt)])
        else:
            raise ValueError(leg)
        legs.insert(0, seg)
        here = seg[0]
    p = np.vstack([*legs, orbit])
    t = np.arange(len(p)) * dt
    return t, np.gradient(p, t, axis=0), p, len(p) - n


CASES = {
    "orbit only": dict(),
    "hover then orbit": dict(approach=[("hover", 5.0)]),
    "climb then orbit": dict(approach=[("climb", 5.0), ("hover", 2.0)]),
    "straight 3 m": dict(approach=[("straight", 3.0, 0.0)]),
    "straight 8 m at 45 deg": dict(approach=[("straight", 8.0, -45.0)]),
    "straight 15 m at 30 deg": dict(approach=[("straight", 15.0, 30.0)]),
    "curved 10 m": dict(approach=[("curve", 10.0, 0.0, 0.3)]),
    "curved 10 m the other way": dict(approach=[("curve", 10.0, 20.0, -0.3)]),
    "from the centre": dict(approach=[("centre",)]),
    "climb, transit, hover": dict(approach=[("climb", 4.0), ("straight", 6.0, 20.0), ("hover", 2.0)]),
    "box": dict(kind="box", size=(3.0, 5.0, 1.5)),
    "box after a transit": dict(kind="box", size=(3.0, 5.0, 1.5), approach=[("straight", 8.0, 0.0)]),
    "box from the centre": dict(kind="box", size=(3.5, 4.5, 1.5), approach=[("centre",)]),
    "climbing cone after a transit": dict(kind="cone", cone_rate_mps=-0.05, climb_mps=0.1,
                                          approach=[("straight", 8.0, 30.0)]),
}


def _orbit_angle_at(t, p, start, i) -> float:
    """The angle swept round the origin from the orbit's start to sample ``i``, rad."""
    a = np.unwrap(np.arctan2(p[start:i + 1, 1], p[start:i + 1, 0]))
    return float(abs(a[-1] - a[0]))


TOL_RAD = math.radians(20.0)


def _assert_start_near(t, p, start, got, tol_s=1.0, tol_rad=TOL_RAD):
    """Found, and within ``tol_s`` or ``tol_rad`` of orbit of the true start; never inside
    the approach by more than ``tol_s``."""
    assert got is not None
    if got < start:
        assert t[start] - t[got] <= tol_s, f"start {t[got]:.2f} s in the approach ({t[start]:.2f})"
    else:
        assert t[got] - t[start] <= tol_s or _orbit_angle_at(t, p, start, got) <= tol_rad, (
            f"start {t[got]:.2f} s, true {t[start]:.2f} s")


@pytest.mark.parametrize("name", list(CASES))
def test_the_start_of_a_crafted_orbit_is_found(name):
    t, v, p, start = flight(**CASES[name])
    for est in (orbit_span(t, v), orbit_span_from_positions(t, p)):
        _assert_start_near(t, p, start, est.start)
        assert est.orbiting and est.swept_rad > math.radians(300)
        assert est.direction == 1
        assert t[-1] - t[est.end] <= 1.0  # it ends where the log does
    est = orbit_span(t, v)
    if CASES[name].get("kind") is None:  # the fitted circle is the orbit
        assert abs(est.radius_m - 3.0) < 0.3
        assert np.hypot(*(est.centre_m + p[0, :2])) < 0.3  # the velocity path begins at 0


@pytest.mark.parametrize("name", [n for n in CASES if "centre" not in n])
def test_half_way_round_the_start_is_already_found(name):
    """Half a revolution in (where the recogniser begins to decide) the approach is out."""
    t, v, p, start = flight(sweep_deg=180.0, **CASES[name])
    _assert_start_near(t, p, start, orbit_span(t, v).start)


def test_from_the_centre_two_thirds_round():
    """The leg out from the centre and a short arc look like a box's corner; by two thirds of
    a turn the orbit is the circle."""
    t, v, p, start = flight(sweep_deg=240.0, approach=[("centre",)])
    _assert_start_near(t, p, start, orbit_span(t, v).start)


def test_known_ambiguities_stay_within_bounds():
    """A transit that meets the orbit at a tangent ends like a box's side: its last metres are
    taken for orbit (within 2.5 s here). Round a long box begun mid-way along a long side,
    the part of the side before the corner moves along the radius more than across it: the
    orbit may be found to begin at the corner (within 60 degrees), never in the approach."""
    for sweep in (180.0, 360.0):
        t, v, p, start = flight(sweep_deg=sweep, approach=[("curve", 10.0, -45.0, -0.4)])
        _assert_start_near(t, p, start, orbit_span(t, v).start, tol_s=2.5)
    t, v, p, start = flight(kind="box", size=(2.5, 5.5, 1.5), approach=[("centre",)])
    _assert_start_near(t, p, start, orbit_span(t, v).start, tol_rad=math.radians(60.0))


def test_the_end_of_an_orbit_followed_by_a_hover_or_a_departure():
    t, v, p, start = flight(sweep_deg=300.0)
    n = len(t)
    dt = t[1] - t[0]
    hover = np.tile(p[-1], (int(4 / dt), 1))
    out = np.array([p[-1, 0], p[-1, 1], 0.0]) / math.hypot(p[-1, 0], p[-1, 1])
    for tail in (hover, p[-1] + np.outer(np.arange(1, int(6 / dt)) * dt, out)):
        pp = np.vstack([p, tail])
        tt = np.arange(len(pp)) * dt
        est = orbit_span_from_positions(tt, pp)
        assert est.start is not None and abs(tt[est.start] - t[start]) <= 1.0
        assert abs(tt[est.end] - t[n - 1]) <= 1.0
        seg = OrbitSegmenter("position")
        for ti, pi in zip(tt, pp, strict=True):
            seg.step(ti, pi)
        assert (seg.span.start, seg.span.end) == (est.start, est.end)


def test_noisy_velocities():
    rng = np.random.default_rng(3)
    for name in ("hover then orbit", "straight 8 m at 45 deg", "box after a transit"):
        t, v, p, start = flight(**CASES[name])
        noisy = v + rng.normal(0.0, 0.15, v.shape)
        _assert_start_near(t, p, start, orbit_span(t, noisy).start)


def test_a_transit_alone_a_hover_alone_a_climb_alone_are_no_orbit():
    dt = 1.0 / RATE_HZ
    t = np.arange(int(20 / dt)) * dt
    straight = np.tile([1.0, 0.3, 0.0], (len(t), 1))
    hover = np.random.default_rng(0).normal(0.0, 0.01, (len(t), 3))
    climb = np.tile([0.0, 0.0, 0.8], (len(t), 1))
    for v in (straight, hover, climb):
        est = orbit_span(t, v)
        assert not est.orbiting and est.turned_round_rad < math.radians(60)


def test_too_short_logs_have_no_orbit_yet():
    for n in (0, 1, 2, 10):
        t = np.arange(n) / RATE_HZ
        v = np.tile([1.0, 0.0, 0.0], (n, 1))
        est = orbit_span(t, v)
        assert est is NO_ORBIT and not est.found and not est.orbiting and est.swept_rad == 0.0
        seg = OrbitSegmenter()
        for ti, vi in zip(t, v, strict=True):
            assert seg.step(ti, vi) is NO_ORBIT


@pytest.mark.parametrize("source", [Source.VELOCITY, Source.POSITION])
@pytest.mark.parametrize("name", ["climb, transit, hover", "from the centre", "box after a transit",
                                  "curved 10 m"])
def test_streaming_equals_arrays_on_every_sample(name, source):
    t, v, p, start = flight(**CASES[name])
    x = v if source is Source.VELOCITY else p
    track = orbit_track(t, x, source)
    lazy = LazyOrbitTrack(t, x, source)
    seg = OrbitSegmenter(source)
    seen = 0
    for i, (ti, xi) in enumerate(zip(t, x, strict=True)):
        got = seg.step(ti, xi)
        for want in (track.at(i), lazy.at(i)):
            assert (got.start, got.end, got.swept_rad, got.turned_rad, got.radius_m,
                    got.direction, got.orbiting) == (
                    want.start, want.end, want.swept_rad, want.turned_rad, want.radius_m,
                    want.direction, want.orbiting)
            if got.found:
                np.testing.assert_array_equal(got.centre_m, want.centre_m)
        seen += got.found
    assert seen > len(t) // 2  # not vacuous
    span = (orbit_span if source is Source.VELOCITY else orbit_span_from_positions)(t, x)
    for want in (track.span, seg.span):
        assert (span.start, span.end, span.swept_rad) == (want.start, want.end, want.swept_rad)


def test_bad_samples_are_dropped_and_counted():
    t, v, p, start = flight(**CASES["straight 8 m at 45 deg"])
    stream_t, stream_v, clean_of = [], [], []  # clean_of: stream index -> clean index or -1
    bad = {15: (t[14], [np.nan, 0.0, 0.0]), 100: (t[99], [1e6, 0.0, 0.0]),
           400: (float("nan"), [0.1, 0.1, 0.0]), 700: (t[699], [np.inf, 0.0, 0.0])}
    for i, (ti, vi) in enumerate(zip(t, v, strict=True)):
        if i in bad:
            stream_t.append(bad[i][0])
            stream_v.append(np.array(bad[i][1]))
            clean_of.append(-1)
        stream_t.append(ti)
        stream_v.append(vi)
        clean_of.append(i)
    seg = OrbitSegmenter()
    for ti, vi in zip(stream_t, stream_v, strict=True):
        seg.step(ti, vi)  # never raises
    seg.step(t[-1] + 1.0, "garbage")
    seg.step(t[-1] + 2.0, [1.0, 2.0])
    assert seg.dropped == len(bad) + 2
    clean = orbit_span(t, v)
    got = seg.estimate
    assert clean_of[got.start] == clean.start and clean_of[got.end] == clean.end
    assert got.swept_rad == clean.swept_rad
    track = orbit_track(np.array(stream_t), np.array(stream_v))  # the arrays drop them too
    assert track.dropped == len(bad)
    assert (track.final.start, track.final.swept_rad) == (got.start, got.swept_rad)


def test_bad_shapes_are_a_clear_error():
    with pytest.raises(ValueError, match="n, 3"):
        orbit_span(np.arange(4.0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n, 3"):
        orbit_span_from_positions(np.arange(4.0), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="velocity"):
        OrbitSegmenter("speed")


@pytest.mark.parametrize("field, value", [
    ("knot_interval_s", 0.0), ("min_speed_mps", -1.0), ("radial_weight", float("nan")),
    ("distance_band", (1.2, 3.0)), ("distance_band", (0.5,)), ("max_knots", 1),
    ("windows", (1, 4)), ("windows", ()), ("refinements", -1), ("max_speed_mps", 0.0),
])
def test_config_validation(field, value):
    with pytest.raises(ValueError, match=field):
        SegmentConfig(**{field: value})


def _knot_tolerance(t, a, b) -> bool:
    return a is not None and b is not None and abs(t[a] - t[b]) <= 0.5 + 1e-9


@settings(max_examples=12, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi), dx=st.floats(-1e3, 1e3), dy=st.floats(-1e3, 1e3),
       dz=st.floats(-50, 50), name=st.sampled_from(["hover then orbit", "straight 8 m at 45 deg",
                                                     "box after a transit", "box from the centre"]))
def test_turning_and_moving_the_flight_does_not_move_the_start(yaw, dx, dy, dz, name):
    t, v, p, start = flight(**CASES[name])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    base = orbit_span(t, v)
    assert _knot_tolerance(t, orbit_span(t, v @ rot.T).start, base.start)
    moved = orbit_span_from_positions(t, p @ rot.T + [dx, dy, dz])
    assert _knot_tolerance(t, moved.start, orbit_span_from_positions(t, p).start)
    mirrored = orbit_span(t, v * [1.0, -1.0, 1.0])  # flown the other way round
    assert mirrored.direction == -base.direction and _knot_tolerance(t, mirrored.start, base.start)


@settings(max_examples=12, deadline=None)
@given(shift=st.floats(-1e5, 1e6), name=st.sampled_from(["climb then orbit", "curved 10 m"]))
def test_a_later_clock_does_not_move_the_start(shift, name):
    t, v, p, start = flight(**CASES[name])
    assert _knot_tolerance(t, orbit_span(t + shift, v).start, orbit_span(t, v).start)
