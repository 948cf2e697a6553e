"""Variable-length motion to fixed length (Algorithm 2 of the reference thesis, §3.1.3).

Input: a partial motion ``x`` of shape ``(m, d)`` (time-major; for velocity commands
``d = 3``, m/s). Output: ``(n, d)``, ``n = 200`` by default (the classifier's input length).

Algorithm 2 as printed is garbled (its loop index ``i`` is never initialised and its window
test ``i % (m (w-1)/(m-n)) == 0`` mixes a float modulus with integer indices). Its intent,
implemented here, is a piecewise aggregate approximation (PAA) whose windows are *spread
evenly* over the motion:

* down (``m > n``): with ``w = ceil(m / n)``, ``a = m - n (w - 1)`` windows average ``w``
  samples and the other ``n - a`` average ``w - 1`` (when ``w = 2`` these pass single samples
  unchanged, as in the thesis); window ``j`` covers ``x[b_j : b_{j+1}]`` with
  ``b_j = floor(j m / n)``, so the long windows are spread evenly, the output has exactly
  ``n`` samples and covers the whole input in order;
* up (``m <= n``): zero padding at the end.

:func:`interpolate` is an alternative for comparison: linear interpolation over normalised
time, scale-free and without padding.

All functions are pure: they never modify their input and always return a new array.
"""

from __future__ import annotations

import numpy as np

#: The classifier's input length in the thesis (the average length of its recorded motions).
DEFAULT_LENGTH = 200


def _check_length(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    return int(n)


def _check_motion(x) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"x must be a 2-D time-major array (m, d), got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError("x is empty: a motion needs at least one sample")
    if not np.all(np.isfinite(arr)):
        raise ValueError("x contains NaN or infinite values")
    return arr


def paa_bounds(m: int, n: int) -> np.ndarray:
    """Window boundaries of the spread PAA of ``m`` samples into ``n`` windows.

    Returns
    -------
    np.ndarray
        ``(n + 1,)`` int, ``b[0] = 0``, ``b[n] = m``; window ``j`` is ``x[b[j]:b[j+1]]``.
        Every window holds ``floor(m/n)`` or ``ceil(m/n)`` samples, the longer ones spread
        evenly (``b_j = floor(j m / n)``).
    """
    n = _check_length(n)
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < n:
        raise ValueError(f"m must be an integer >= n = {n}, got {m!r}")
    j = np.arange(n + 1, dtype=np.int64)
    return (j * int(m)) // n


def paa(x, n: int) -> np.ndarray:
    """Piecewise aggregate approximation with evenly spread windows (Algorithm 2, down).

    Parameters
    ----------
    x : array_like, (m, d)
        Motion, time-major, ``m >= n``.
    n : int
        Output length.

    Returns
    -------
    np.ndarray
        ``(n, d)``: ``X_j`` is the mean of window ``j`` of :func:`paa_bounds`. Exact
        property: ``sum_j L_j X_j = sum_i x_i`` with ``L_j`` the window lengths, i.e. the
        length-weighted output mean equals the input mean.
    """
    arr = _check_motion(x)
    n = _check_length(n)
    m = arr.shape[0]
    if m < n:
        raise ValueError(f"paa needs at least n = {n} samples, got m = {m}; use zero_pad")
    bounds = paa_bounds(m, n)
    lengths = np.diff(bounds).astype(float)
    sums = np.add.reduceat(arr, bounds[:-1], axis=0)
    return sums / lengths[:, None]


def zero_pad(x, n: int) -> np.ndarray:
    """Append zero samples to reach length ``n`` (Algorithm 2, up).

    Parameters
    ----------
    x : array_like, (m, d)
        Motion, ``m <= n``.
    n : int
        Output length.

    Returns
    -------
    np.ndarray
        ``(n, d)``: the first ``m`` rows are ``x``, the rest are zero.
    """
    arr = _check_motion(x)
    n = _check_length(n)
    m = arr.shape[0]
    if m > n:
        raise ValueError(f"zero_pad needs at most n = {n} samples, got m = {m}; use paa")
    out = np.zeros((n, arr.shape[1]))
    out[:m] = arr
    return out


def resample(x, n: int = DEFAULT_LENGTH) -> np.ndarray:
    """Algorithm 2: :func:`paa` down to ``n`` if ``m > n``, else :func:`zero_pad` up.

    Parameters
    ----------
    x : array_like, (m, d)
        Motion, time-major.
    n : int
        Output length (200 in the thesis).

    Returns
    -------
    np.ndarray
        ``(n, d)``.
    """
    arr = _check_motion(x)
    n = _check_length(n)
    if arr.shape[0] > n:
        return paa(arr, n)
    return zero_pad(arr, n)


def interpolation_weights(m, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the ``n`` outputs of linear interpolation fall in motions of ``m[i]`` samples.

    Output ``j`` of row ``i`` sits at input position ``j (m_i - 1) / (n - 1)`` (the last
    exactly at ``m_i - 1``): between samples ``lo`` and ``hi`` at fraction ``frac``.

    Returns
    -------
    lo, hi : np.ndarray
        ``(b, n)`` int sample indices (``hi = lo`` for a single-sample motion).
    frac : np.ndarray
        ``(b, n)`` float in [0, 1].
    """
    m = np.asarray(m, dtype=np.int64).reshape(-1)
    n = _check_length(n)
    if n == 1:
        pos = np.zeros((len(m), 1))
    else:
        pos = np.arange(n)[None, :] * ((m - 1) / (n - 1))[:, None]
        pos[:, -1] = m - 1
    lo = np.minimum(np.floor(pos).astype(np.int64), np.maximum(m - 2, 0)[:, None])
    hi = np.minimum(lo + 1, (m - 1)[:, None])
    return lo, hi, pos - lo


def interpolate(x, n: int = DEFAULT_LENGTH) -> np.ndarray:
    """Linear interpolation over normalised time, an alternative to :func:`resample`.

    Sample ``i`` of ``m`` sits at normalised time ``i / (m - 1)``; the output samples sit at
    ``j / (n - 1)``. Unlike zero padding it is scale-free in time (a motion flown twice as
    slowly gives the same output) and never inserts zeros. The first and last samples are
    kept; a single-sample motion is repeated.

    Parameters
    ----------
    x : array_like, (m, d)
        Motion, time-major, equally spaced in time.
    n : int
        Output length.

    Returns
    -------
    np.ndarray
        ``(n, d)``.
    """
    arr = _check_motion(x)
    lo, hi, frac = (w[0] for w in interpolation_weights([arr.shape[0]], n))
    return (1.0 - frac)[:, None] * arr[lo] + frac[:, None] * arr[hi]
