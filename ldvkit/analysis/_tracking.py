"""Shared helpers: the pre-impact noise level of a map and the leading (front-most) peak tracker."""
from __future__ import annotations

import warnings

import numpy as np

from .._blocks import block_length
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


def leading_peak(v, *, fraction=0.3, floor=None, block=None):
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
    block : int, optional
        Time samples handled at once (default: :data:`~ldvkit._blocks.BLOCK_VALUES` values per
        block, ``BLOCK_VALUES // n_p`` samples). The result does not depend on it.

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

    Memory: one trace set (one index of the leading axes) and ``block`` time samples at a time, the
    running maximum carried from block to block; the temporaries are a few ``n_p x block`` arrays
    (a few MB), whatever the size of ``v`` (no float copy of ``v`` is made).
    """
    v = np.asarray(v)
    if not (0.0 < fraction < 1.0):
        raise ValueError(f"fraction={fraction!r}; need 0 < fraction < 1")
    if v.ndim < 2:
        raise AnalysisError(f"need velocities of shape (..., n_p, n_t); got shape {v.shape}")
    n_p, n_t = v.shape[-2:]
    if n_p < 2:
        raise AnalysisError(f"need at least 2 particles to find a peak along the chain; got {n_p}")
    lead = v.shape[:-2]
    fl = None
    if floor is not None:
        fl = np.asarray(floor, dtype=float)
        if fl.ndim > 0:
            fl = np.broadcast_to(np.nan_to_num(fl, nan=np.inf), lead + (n_p,))   # one floor per trace
    if block is None:
        block = block_length(n_p)
    elif isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
        raise ValueError(f"block={block!r}; need an integer >= 1")
    out = np.empty(lead + (n_t,), dtype=int)
    for ix in np.ndindex(*lead):
        carry = -1                                   # running maximum so far (no peak found yet)
        for i0 in range(0, n_t, block):
            i1 = min(i0 + block, n_t)
            x = v[ix + (slice(None), slice(i0, i1))]
            w = np.where(np.isnan(x), -np.inf, x).astype(float, copy=False)
            cand = w > fraction * np.max(w, axis=0)
            cand &= w > 0
            cand[1:] &= w[1:] >= w[:-1]              # >= the neighbour before (particle 0 has none)
            cand[:-1] &= w[:-1] >= w[1:]             # >= the neighbour after (the last particle has none)
            if fl is not None:
                cand &= w > (fl[ix][:, None] if fl.ndim > 0 else fl)
            front = np.where(cand.any(axis=0), n_p - 1 - np.argmax(cand[::-1], axis=0), -1)
            front = np.maximum.accumulate(np.maximum(front, carry))
            out[ix + (slice(i0, i1),)] = front
            carry = int(front[-1])
    return out
