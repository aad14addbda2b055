"""Shared helpers: the pre-impact noise level of a map and the leading (front-most) peak tracker."""
from __future__ import annotations

import warnings

import numpy as np

from ._errors import AnalysisError

__all__ = ["noise_sigma", "leading_peak"]


def noise_sigma(surface_map, *, min_samples=16):
    """Noise standard deviation of each trace from its pre-impact baseline (t < 0).

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
    min_samples : int
        Fewer pre-impact samples than this (a simulation starts at t = 0) give 0 (noise-free).

    Returns
    -------
    sigma : ndarray, shape (n_rep, n_p), m/s
        Standard deviation (ddof=1) of the samples with t < 0; NaN for a missing trace.
    """
    pre = surface_map.t < 0
    n_rep, n_p = surface_map.v.shape[:2]
    if pre.sum() < min_samples:
        out = np.zeros((n_rep, n_p))
        out[surface_map.missing] = np.nan
        return out
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)         # all-NaN (missing) traces give NaN
        return np.nanstd(surface_map.v[..., pre], axis=-1, ddof=1)


def leading_peak(v, *, fraction=0.3, floor=None):
    """Index of the leading (front-most) velocity peak along the chain at each time, tracked forward.

    Parameters
    ----------
    v : ndarray, shape (..., n_p, n_t), m/s
        Velocities of consecutive particles (particle axis -2, time last).
    fraction : float
        A candidate must exceed ``fraction`` times the largest velocity along the chain at that time.
    floor : ndarray or float, optional, m/s
        A candidate must also exceed this (e.g. a few noise sigmas), broadcast against
        ``v[..., :, 0]`` (one value per trace) or a scalar.

    Returns
    -------
    idx : ndarray of int, shape (..., n_t)
        0-based particle index of the leading peak; -1 before any peak is found.

    Notes
    -----
    At each time, candidates are particles whose velocity (positive toward the far end) is a
    local maximum along the chain (>= both neighbours; an end particle compares with its one
    neighbour) and above the thresholds; the front-most candidate is taken. Its running maximum
    over time is returned, so the tracked peak moves forward monotonically and never jumps back
    into the tail, a trailing pulse, or a reflection travelling back from the wall.
    """
    v = np.asarray(v, dtype=float)
    if not (0.0 < fraction < 1.0):
        raise ValueError(f"fraction={fraction!r}; need 0 < fraction < 1")
    w = np.where(np.isnan(v), -np.inf, v)
    n_p = w.shape[-2]
    if n_p < 2:
        raise AnalysisError(f"need at least 2 particles to find a peak along the chain; got {n_p}")
    left = np.concatenate([np.full_like(w[..., :1, :], -np.inf), w[..., :-1, :]], axis=-2)
    right = np.concatenate([w[..., 1:, :], np.full_like(w[..., :1, :], -np.inf)], axis=-2)
    vmax = np.max(w, axis=-2, keepdims=True)
    cand = (w >= left) & (w >= right) & (w > fraction * vmax) & (w > 0)
    if floor is not None:
        fl = np.asarray(floor, dtype=float)
        if fl.ndim > 0:
            fl = np.nan_to_num(fl, nan=np.inf)[..., None]
        cand &= w > fl
    pos = np.arange(n_p).reshape((n_p, 1))
    front = np.max(np.where(cand, pos, -1), axis=-2)
    return np.maximum.accumulate(front, axis=-1)
