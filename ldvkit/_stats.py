"""Low-level numeric rules written once: the step of a uniform grid, NaN-aware statistics and the
parabolic sub-sample peak vertex (the cross-correlation lag, arrival peaks, spectral peaks).

A leaf module (imports numpy only), so every layer (``shot``, ``surface``, ``align``, ``stitch``,
``analysis``, ``report``) can use it.
"""
from __future__ import annotations

import numpy as np

__all__ = ["grid_step", "nan_stats", "parabolic_vertex"]


def grid_step(t) -> float:
    """Step of a uniform grid, ``(t[-1] - t[0]) / (n - 1)``; NaN for fewer than 2 samples.

    Parameters
    ----------
    t : array_like, shape (n,)

    Returns
    -------
    float
        Same unit as `t`.

    Examples
    --------
    >>> grid_step([0.0, 1e-6, 2e-6])
    1e-06
    >>> import math; math.isnan(grid_step([5.0]))
    True
    """
    t = np.asarray(t, dtype=np.float64).ravel()
    if t.size < 2:
        return float("nan")
    return float((t[-1] - t[0]) / (t.size - 1))


def nan_stats(x, axis: int = 0, *, ddof: int = 1):
    """Mean, standard deviation and count over one axis, ignoring non-finite values.

    The rule for statistics over repetitions: a missing trace (NaN) does not count; the mean is NaN
    where no value is finite; the standard deviation (``ddof`` 1 by default) is NaN where fewer than
    ``ddof + 1`` values are finite (one repetition has no error bar).

    Parameters
    ----------
    x : array_like
    axis : int
    ddof : int

    Returns
    -------
    mean, std : ndarray, float64
        `x`'s shape without `axis`.
    n : ndarray of int
        Finite values counted.

    Examples
    --------
    >>> import numpy as np
    >>> m, s, n = nan_stats(np.array([[1.0, 2.0], [3.0, np.nan]]))
    >>> m.tolist(), n.tolist(), bool(np.isnan(s[1]))
    ([2.0, 2.0], [2, 1], True)
    """
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    n = ok.sum(axis=axis)
    s = np.where(ok, x, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, s / np.maximum(n, 1), np.nan)
        dev = np.where(ok, x - np.expand_dims(mean, axis), 0.0)
        std = np.where(n > ddof, np.sqrt((dev ** 2).sum(axis=axis) / np.maximum(n - ddof, 1)), np.nan)
    return mean, std, n


def parabolic_vertex(y0, y1, y2):
    """Vertex of the parabola through three equally spaced samples around a maximum.

    Parameters
    ----------
    y0, y1, y2 : float or ndarray
        Samples before, at and after the largest one (arrays: one vertex per element, broadcast).

    Returns
    -------
    offset : float or ndarray
        Vertex position relative to ``y1``, in samples, clipped to [-0.5, 0.5] (0 where the three
        samples are not concave).
    value : float or ndarray
        The parabola's value there (same unit as the samples).

    Examples
    --------
    >>> f = lambda x: 1.0 - (x - 0.25) ** 2                 # vertex at x = 0.25, value 1
    >>> parabolic_vertex(f(-1.0), f(0.0), f(1.0))
    (0.25, 1.0)
    """
    den = y0 - 2.0 * y1 + y2
    if np.ndim(den) == 0:
        off = 0.5 * (y0 - y2) / den if den < 0 else 0.0
        off = min(max(off, -0.5), 0.5)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.clip(np.where(den < 0, 0.5 * (y0 - y2) / den, 0.0), -0.5, 0.5)
    return off, y1 - 0.25 * (y0 - y2) * off
