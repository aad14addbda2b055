"""Locating the anti-resonances and resonances in a mass-ratio scan of ``E_lead(P2) / E_lead(P1)``.

Anti-resonances are the maxima of the kept fraction (it reaches 1: no shedding), resonances its
minima.  The scan starts on a log-spaced grid; each round adds points around every extremum
(:func:`refine_points`); the final positions are the vertices of parabolas fitted in log mass
ratio to the five points nearest each extremum (:func:`locate_extrema`).
"""
from __future__ import annotations

import numpy as np

__all__ = ["coarse_points", "local_extrema", "refine_points", "locate_extrema", "NOISE_FLOOR"]

#: Extrema with a prominence below this (in the kept fraction) are taken for noise, not physics: the
#: ratio is reproducible to ~1e-7 (exact energies, 11-particle window; 250 kHz and 1 MHz samples
#: agree to 1e-7 off resonance), the shallowest true dips (next to AR7/AR8) are ~1e-4 deep.
NOISE_FLOOR = 1e-6


def coarse_points(n, lo, hi):
    """``n`` log-spaced mass ratios from ``lo`` to ``hi`` (both included)."""
    return np.geomspace(float(lo), float(hi), int(n))


def _prominent(y, i, kind, floor):
    """True when point i stands out from the nearest points on both sides that are beyond it by ``floor``."""
    sign = 1.0 if kind == "max" else -1.0
    z = sign * y
    # walk out until the curve has dropped by the floor or turns back above the extremum
    left = z[:i]
    right = z[i + 1:]
    dl = z[i] - (left.min() if left.size else -np.inf)
    dr = z[i] - (right.min() if right.size else -np.inf)
    return min(dl, dr) >= floor


def local_extrema(x, y, *, floor=NOISE_FLOOR):
    """Indices of the local maxima and minima of y(x) (x ascending), with prominence >= ``floor``.

    A maximum at the upper end (x = 1, the homogeneous chain) counts as a maximum.

    Returns
    -------
    maxima, minima : list of int
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    idx = np.flatnonzero(ok)
    ys = y[idx]
    maxima, minima = [], []
    n = ys.size
    for j in range(n):
        lo, hi = max(0, j - 1), min(n, j + 2)
        nb = np.concatenate([ys[lo:j], ys[j + 1:hi]])
        if nb.size == 0:
            continue
        # local window for prominence: up to the next extremum of the other kind on each side
        if j == n - 1 and ys[j] > ys[j - 1]:
            maxima.append(int(idx[j]))
            continue
        if j == 0 or j == n - 1:
            continue
        if ys[j] > ys[j - 1] and ys[j] >= ys[j + 1]:
            a, b = _valley_bounds(ys, j, "max")
            if _prominent(ys[a:b + 1], j - a, "max", floor):
                maxima.append(int(idx[j]))
        elif ys[j] < ys[j - 1] and ys[j] <= ys[j + 1]:
            a, b = _valley_bounds(ys, j, "min")
            if _prominent(ys[a:b + 1], j - a, "min", floor):
                minima.append(int(idx[j]))
    return maxima, minima


def _valley_bounds(y, j, kind):
    """The stretch around j over which y falls (max) or rises (min) monotonically away from j."""
    sign = 1.0 if kind == "max" else -1.0
    z = sign * y
    a = j
    while a > 0 and z[a - 1] <= z[a]:
        a -= 1
    b = j
    while b < y.size - 1 and z[b + 1] <= z[b]:
        b += 1
    return a, b


def refine_points(x, y, n_new, *, round_index=0, min_x=0.0, floor=NOISE_FLOOR):
    """New mass ratios around every extremum of the points evaluated so far.

    Parameters
    ----------
    x, y : ndarray
        Evaluated mass ratios (ascending) and kept fractions.
    n_new : int
        Points added per extremum: evenly in log between its neighbours (round 0) or within one
        current spacing on each side (later rounds).
    round_index : int
    min_x : float
        Extrema below this mass ratio are left unrefined.

    Returns
    -------
    ndarray
        New mass ratios (not already in ``x``), ascending.
    """
    x = np.asarray(x, dtype=float)
    if np.any(np.diff(x) <= 0):
        raise ValueError("refine_points needs strictly ascending mass ratios x")
    maxima, minima = local_extrema(x, y, floor=floor)
    new = []
    lx = np.log(x)
    for i in maxima + minima:
        if x[i] < min_x:
            continue
        if i == x.size - 1:           # the homogeneous chain (x = 1) is the range's end: nothing beyond
            continue
        a, b = max(i - 1, 0), min(i + 1, x.size - 1)
        if round_index == 0:
            pts = np.linspace(lx[a], lx[b], n_new + 2)[1:-1]
        else:
            h = min(lx[i] - lx[a], lx[b] - lx[i])
            pts = lx[i] + np.linspace(-h, h, n_new + 2)[1:-1]
        new.extend(np.exp(pts))
    new = np.unique(np.round(np.asarray(new, dtype=float), 10))
    if new.size:
        new = new[np.min(np.abs(new[:, None] - x[None, :]), axis=1) > 1e-9 * new]
    return new


def _vertex(lx, y, i):
    """Vertex (log x, y) of the parabola through the 5 points nearest i (or 3 near the edge)."""
    n = lx.size
    lo, hi = max(0, i - 2), min(n, i + 3)
    if hi - lo < 3:
        return lx[i], y[i]
    c = np.polyfit(lx[lo:hi] - lx[i], y[lo:hi], 2)
    if c[0] == 0:
        return lx[i], y[i]
    xv = -c[1] / (2 * c[0])
    if not (lx[lo] - lx[i] <= xv <= lx[hi - 1] - lx[i]):
        return lx[i], y[i]
    return lx[i] + xv, float(np.polyval(c, xv))


def locate_extrema(x, y, *, floor=NOISE_FLOOR, reach=0.99):
    """Anti-resonances (descending mass ratio: AR1, AR2, ...) and resonances (R1, R2, ...).

    An anti-resonance is a local maximum where the kept fraction reaches 1 (>= ``reach``: the
    pulse sheds nothing); a resonance is the deepest local minimum between two neighbouring
    anti-resonances (they interlace).  Other local extrema (e.g. the bump the beating packet
    makes near R1) are listed in ``other_extrema``, not dropped.

    Returns
    -------
    dict
        ``anti_resonances``, ``resonances``: lists of ``{"mass_ratio", "kept_fraction"}``;
        ``other_extrema``: ``{"kind", "mass_ratio", "kept_fraction"}``.
    """
    order = np.argsort(x)
    x = np.asarray(x, dtype=float)[order]
    y = np.asarray(y, dtype=float)[order]
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    lx = np.log(x)
    maxima, minima = local_extrema(x, y, floor=floor)

    def point(i):
        if i == x.size - 1:
            return {"mass_ratio": float(x[i]), "kept_fraction": float(y[i])}
        v, yy = _vertex(lx, y, i)
        return {"mass_ratio": float(np.exp(v)), "kept_fraction": float(yy)}

    ar_idx = sorted((i for i in maxima if y[i] >= reach), key=lambda j: -x[j])
    other = [dict(kind="maximum", **point(i)) for i in maxima if y[i] < reach]
    res_idx = []
    for hi_i, lo_i in zip(ar_idx[:-1], ar_idx[1:]):
        between = [i for i in minima if x[lo_i] < x[i] < x[hi_i]]
        if between:
            deepest = min(between, key=lambda j: y[j])
            res_idx.append(deepest)
            other += [dict(kind="minimum", **point(i)) for i in between if i != deepest]
    below = [i for i in minima if ar_idx and x[i] < x[ar_idx[-1]]]
    other += [dict(kind="minimum", **point(i)) for i in below]
    return {"anti_resonances": [point(i) for i in ar_idx], "resonances": [point(i) for i in res_idx],
            "other_extrema": sorted(other, key=lambda d: -d["mass_ratio"])}
