"""``np.unique``, ``np.median`` and ``np.percentile`` of 1-d arrays without ``numpy.ma``.

NumPy's ``unique`` (``percentile`` uses it) asks ``np.ma.is_masked`` and ``median``
``np.ma.isMaskedArray``, which imports
``numpy.ma`` (about a sixth of NumPy's own import time) on first use: ``log-info`` reads a log
without it. Same results as NumPy's for the 1-d arrays the reader passes.
"""

from __future__ import annotations

import math

import numpy as np


def unique(a: np.ndarray) -> list:
    """The distinct values of a 1-d array, sorted, as Python numbers (``np.unique(a).tolist()``)."""
    s = np.sort(np.asarray(a).ravel())
    if len(s) == 0:
        return []
    return s[np.concatenate(([True], s[1:] != s[:-1]))].tolist()


def median(a: np.ndarray) -> float:
    """The median of a 1-d array as a float (``float(np.median(a))``: NaN if it holds a NaN
    or is empty)."""
    a = np.asarray(a, dtype=float).ravel()
    n = len(a)
    if n == 0 or np.isnan(a).any():
        return math.nan
    k = n // 2
    if n % 2:
        return float(np.partition(a, k)[k])
    p = np.partition(a, [k - 1, k])
    return float((p[k - 1] + p[k]) / 2)


def percentile(a: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of a 1-d array, NumPy's default ('linear') method
    (``float(np.percentile(a, q))``; NaN if it holds a NaN or is empty)."""
    a = np.asarray(a, dtype=float).ravel()
    n = len(a)
    if n == 0 or np.isnan(a).any():
        return math.nan
    q = q / 100.0
    x = (n - 1) * q  # NumPy's virtual index of the 'linear' method, rounded alike
    lo = int(math.floor(x))
    hi = min(lo + 1, n - 1)
    p = np.partition(a, [lo, hi])
    t = x - lo
    lo_v, hi_v = float(p[lo]), float(p[hi])
    d = hi_v - lo_v  # NumPy's _lerp: from the nearer end
    return lo_v + d * t if t < 0.5 else hi_v - d * (1 - t)
