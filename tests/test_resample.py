"""Tests of Algorithm 2 (spread PAA down, zero padding up) and the interpolation alternative."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from autocomplete3d.resample import interpolate, paa, paa_bounds, resample, zero_pad

finite = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, allow_infinity=False)


@st.composite
def motion_and_n(draw, down: bool | None = None):
    n = draw(st.integers(min_value=1, max_value=60))
    if down is True:
        m = draw(st.integers(min_value=n, max_value=400))
    elif down is False:
        m = draw(st.integers(min_value=1, max_value=n))
    else:
        m = draw(st.integers(min_value=1, max_value=400))
    d = draw(st.integers(min_value=1, max_value=3))
    x = draw(arrays(np.float64, (m, d), elements=finite))
    return x, n


@settings(max_examples=200, deadline=None)
@given(motion_and_n())
def test_resample_length_is_exactly_n(case):
    x, n = case
    out = resample(x, n)
    assert out.shape == (n, x.shape[1])
    assert interpolate(x, n).shape == (n, x.shape[1])


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=1, max_value=300), st.integers(min_value=0, max_value=900))
def test_paa_bounds_cover_input_with_spread_windows(n, extra):
    m = n + extra
    b = paa_bounds(m, n)
    lengths = np.diff(b)
    assert b[0] == 0 and b[-1] == m and len(b) == n + 1
    w = math.ceil(m / n)
    # Algorithm 2: windows of w samples, the rest of w - 1 (all w when n divides m).
    assert set(lengths.tolist()) <= {w - 1, w}
    assert lengths.min() >= 1
    # Spread evenly: any run of k consecutive windows holds within 1 of k m / n samples.
    for k in (1, max(1, n // 3), n):
        run = b[k:] - b[:-k]
        assert np.all(np.abs(run - k * m / n) < 1.0)


@settings(max_examples=200, deadline=None)
@given(motion_and_n(down=True))
def test_paa_preserves_weighted_mean(case):
    """Exact property: sum_j L_j X_j == sum_i x_i (L_j the window lengths)."""
    x, n = case
    out = paa(x, n)
    lengths = np.diff(paa_bounds(x.shape[0], n))
    np.testing.assert_allclose(
        (lengths[:, None] * out).sum(0), x.sum(0), atol=1e-9 * x.shape[0] * 50
    )
    np.testing.assert_allclose(
        (lengths[:, None] * out).sum(0) / x.shape[0], x.mean(0), atol=1e-9 * 50
    )


@settings(max_examples=200, deadline=None)
@given(motion_and_n(down=True))
def test_paa_windows_bounded_by_their_samples(case):
    x, n = case
    out = paa(x, n)
    b = paa_bounds(x.shape[0], n)
    for j in range(n):
        win = x[b[j] : b[j + 1]]
        assert np.all(out[j] >= win.min(0) - 1e-9) and np.all(out[j] <= win.max(0) + 1e-9)


@settings(max_examples=200, deadline=None)
@given(motion_and_n())
def test_order_preserved_monotone_in_monotone_out(case):
    x, n = case
    mono = np.sort(x, axis=0)
    out = paa(mono, n) if mono.shape[0] >= n else interpolate(mono, n)
    assert np.all(np.diff(out, axis=0) >= -1e-9)
    assert np.all(np.diff(interpolate(mono, n), axis=0) >= -1e-9)
    if mono.shape[0] > n:
        assert np.all(np.diff(resample(mono, n), axis=0) >= -1e-9)


@settings(max_examples=200, deadline=None)
@given(motion_and_n(down=False))
def test_zero_pad_keeps_prefix_and_appends_zeros(case):
    x, n = case
    out = zero_pad(x, n)
    m = x.shape[0]
    np.testing.assert_array_equal(out[:m], x)
    np.testing.assert_array_equal(out[m:], 0.0)
    np.testing.assert_array_equal(resample(x, n), out)


def test_paa_equal_length_is_identity_and_exact_multiple_is_block_mean():
    x = np.arange(12.0).reshape(6, 2)
    np.testing.assert_array_equal(paa(x, 6), x)
    np.testing.assert_array_equal(paa(x, 3), [[1.0, 2.0], [5.0, 6.0], [9.0, 10.0]])


def test_paa_golden_small_case():
    # m = 5, n = 3: bounds floor(j*5/3) = 0, 1, 3, 5 -> windows [0], [1, 2], [3, 4].
    x = np.array([[0.0], [1.0], [2.0], [3.0], [4.0]])
    np.testing.assert_array_equal(paa_bounds(5, 3), [0, 1, 3, 5])
    np.testing.assert_array_equal(paa(x, 3), [[0.0], [1.5], [3.5]])


def test_thesis_length_450_to_200():
    # w = ceil(450/200) = 3: 50 windows of 3 and 150 windows of 2.
    lengths = np.diff(paa_bounds(450, 200))
    assert (lengths == 3).sum() == 50 and (lengths == 2).sum() == 150
    # 260 -> 200: w = 2, 60 windows average 2 samples and 140 pass single samples.
    lengths = np.diff(paa_bounds(260, 200))
    assert (lengths == 2).sum() == 60 and (lengths == 1).sum() == 140


def test_inputs_not_modified():
    x = np.arange(30.0).reshape(10, 3)
    before = x.copy()
    for f in (paa, zero_pad, resample, interpolate):
        f(x, 10)
    np.testing.assert_array_equal(x, before)


def test_interpolate_is_scale_free_in_time():
    s = np.linspace(0, 1, 101)
    slow = np.stack([np.sin(3 * s), s**2], 1)
    s2 = np.linspace(0, 1, 201)
    fast = np.stack([np.sin(3 * s2), s2**2], 1)
    np.testing.assert_allclose(interpolate(slow, 50), interpolate(fast, 50), atol=2e-4)
    np.testing.assert_array_equal(interpolate(slow, 50)[[0, -1]], slow[[0, -1]])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: resample(np.zeros((0, 3)), 10), "empty"),
        (lambda: resample(np.zeros(5), 10), "2-D"),
        (lambda: resample(np.full((4, 3), np.nan), 10), "NaN"),
        (lambda: resample(np.zeros((4, 3)), 0), "n must be"),
        (lambda: resample(np.zeros((4, 3)), 2.5), "n must be"),
        (lambda: resample(np.zeros((4, 3)), True), "n must be"),
        (lambda: paa(np.zeros((4, 3)), 10), "zero_pad"),
        (lambda: zero_pad(np.zeros((40, 3)), 10), "paa"),
        (lambda: paa_bounds(3, 10), "m must be"),
    ],
)
def test_bad_input_raises_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()
