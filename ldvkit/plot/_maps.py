"""Surface maps (particle x time colour maps of a :class:`~ldvkit.SurfaceMap`), drawn block by block."""
from __future__ import annotations

import numpy as np

from .._stats import nan_stats
from .. import _blocks
from ._axes import _ax, _ms, _mesh, _cmap, _integer_axis

__all__ = ["MAX_IMAGE_COLUMNS", "surface_image", "surface_percentile", "surface_map"]


#: Time columns a surface-map image keeps at most: longer maps are averaged in bins of whole samples before
#: drawing (a ~900 px figure shows no more, and the renderer's resampling of a 300 x 40,000 image needs GBs).
MAX_IMAGE_COLUMNS = 4000


def _bin_columns(t, z, max_columns):
    """``(t, z)`` with consecutive time columns averaged in bins of ``ceil(n_t / max_columns)`` samples
    (NaN-aware; a trailing partial bin is averaged on its own); unchanged when short enough."""
    n = t.size
    k = int(np.ceil(n / max_columns))
    if k <= 1:
        return t, z
    return _bin_times(t, k), _bin_block(z, k)


def _bin_times(t, k):
    """Mean of ``t`` in bins of ``k`` consecutive samples (the last one partial)."""
    n = t.size
    edges = np.arange(0, n, k)
    return np.add.reduceat(t, edges) / np.diff(np.append(edges, n))


def _bin_block(z, k):
    """NaN-aware mean of ``z``'s columns in bins of ``k`` (the last one partial); ``z`` itself when k is 1."""
    if k <= 1:
        return z
    edges = np.arange(0, z.shape[-1], k)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(z)
        s = np.add.reduceat(np.where(ok, z, 0.0), edges, axis=1)
        c = np.add.reduceat(ok.astype(np.int32), edges, axis=1)
        return np.where(c > 0, s / np.maximum(c, 1), np.nan)


def _column_blocks(smap, n_cols, k=1):
    """Slices of the first ``n_cols`` time columns, whole bins of ``k`` each, about
    :data:`~ldvkit._blocks.BLOCK_VALUES` values of ``smap.v`` per block."""
    per_col = max(1, smap.n_rep * smap.n_p)
    width = max(k, _blocks.block_length(per_col) // k * k)
    return [slice(a, min(a + width, n_cols)) for a in range(0, n_cols, width)]


def _statistic_block(smap, statistic, cols):
    """``statistic`` over repetitions (as :func:`surface_map`) of the time columns ``cols`` (a slice),
    (n_p, n_cols) float64; equal, element for element, to the same columns of the whole map's statistic
    (:func:`ldvkit._stats.nan_stats` works per element)."""
    if isinstance(statistic, (int, np.integer)):
        return np.asarray(smap.v[int(statistic), :, cols], dtype=float)
    if statistic == "mean":
        return nan_stats(smap.v[:, :, cols], axis=0)[0]
    return nan_stats(smap.v[:, :, cols], axis=0, ddof=1)[1]


def _check_statistic(statistic):
    if not (isinstance(statistic, (int, np.integer)) or statistic in ("mean", "std")):
        raise ValueError(f"Unknown statistic: {statistic!r}; use 'mean', 'std' or a repetition index")


def _n_shown(t, t_max):
    """Number of leading samples of the increasing grid ``t`` at or before ``t_max`` (all when None)."""
    return t.size if t_max is None else int(np.searchsorted(t, t_max, side="right"))


def surface_image(smap, statistic="mean", *, t_max=None, max_columns=MAX_IMAGE_COLUMNS):
    """The image :func:`surface_map` draws: ``statistic`` over repetitions, time columns up to ``t_max``
    averaged in bins of ``ceil(n_t / max_columns)`` samples (NaN-aware, as :func:`_bin_columns`).

    Memory: the map is walked in blocks of time columns
    (:data:`~ldvkit._blocks.BLOCK_VALUES` values), so besides the result
    (n_p x at most ``max_columns``) only a few block-sized temporaries exist; the whole map's statistic is
    never formed.  The values equal binning the whole map's statistic.

    Returns
    -------
    t : ndarray, shape (n_cols,), s
        Bin centres (mean time of each bin).
    z : ndarray, shape (n_p, n_cols), float64
    """
    _check_statistic(statistic)
    t = np.asarray(smap.t, dtype=float)
    n = _n_shown(t, t_max)
    t = t[:n]
    k = max(1, int(np.ceil(n / max_columns)))
    parts = [_bin_block(_statistic_block(smap, statistic, sl), k) for sl in _column_blocks(smap, n, k)]
    z = np.concatenate(parts, axis=1) if parts else np.empty((smap.n_p, 0))
    return (_bin_times(t, k) if k > 1 else t), z


def surface_percentile(smap, q, statistic="mean", *, t_max=None):
    """The ``q``-th percentile of the finite values of ``statistic`` over repetitions (unbinned), as
    ``np.percentile(z[np.isfinite(z)], q)`` on the whole map's statistic ``z`` (the same value: the same
    values are partitioned); NaN when none is finite.

    Memory: one float64 buffer of the finite values (at most n_p x n_t, a map's size over ``n_rep``),
    partitioned in place, plus block-sized temporaries (:func:`surface_image`).
    """
    _check_statistic(statistic)
    t = np.asarray(smap.t, dtype=float)
    n = _n_shown(t, t_max)
    buf = np.empty(smap.n_p * n)          # pages are only touched as finite values are written
    m = 0
    for sl in _column_blocks(smap, n):
        z = _statistic_block(smap, statistic, sl)
        f = z[np.isfinite(z)]
        buf[m:m + f.size] = f
        m += f.size
    if m == 0:
        return float("nan")
    return float(np.percentile(buf[:m], q, overwrite_input=True))


def surface_map(smap, ax=None, *, statistic="mean", cmap="viridis", vmin=None, vmax=None,
                colorbar=True, title=None, t_max=None):
    """Particle-versus-time map of particle velocity (the paper's Fig. 2).

    Parameters
    ----------
    smap : SurfaceMap
    ax : matplotlib Axes, optional
    statistic : {"mean", "std"} or int
        Mean or standard deviation (ddof=1) over repetitions, or one repetition's index.
    cmap : str
    vmin, vmax : float, m/s, optional
        Colour range (default: 0 to the 99.9th percentile of the finite values).
    colorbar : bool
    title : str, optional
    t_max : float, s, optional
        Last time shown.

    Returns
    -------
    Axes

    Notes
    -----
    Memory: the image is computed by :func:`surface_image` (binned to at most :data:`MAX_IMAGE_COLUMNS`
    time columns block by block, never the whole map's statistic) and the default colour range by
    :func:`surface_percentile` (one buffer of the statistic's finite values, n_p x n_t at most): beyond the
    figure, the peak is about the map's size over its repetitions.
    """
    ax = _ax(ax)
    _check_statistic(statistic)
    if vmax is None:
        vmax = surface_percentile(smap, 99.9, statistic, t_max=t_max)
        if not vmax > 0:          # NaN (nothing finite) too
            vmax = 1.0
    if vmin is None:
        vmin = 0.0 if statistic != "std" else 0.0
    t, z = surface_image(smap, statistic, t_max=t_max)
    mesh = _mesh(ax, _ms(t), smap.particles, z, cmap=_cmap(cmap), vmin=vmin, vmax=vmax)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("particle number")
    _integer_axis(ax.yaxis)
    if smap.particles.size > 1:
        ax.set_ylim(smap.particles[0] - 0.5, smap.particles[-1] + 0.5)
    if title:
        ax.set_title(title)
    if colorbar:
        label = "velocity s.d. (m/s)" if statistic == "std" else "velocity (m/s)"
        ax.figure.colorbar(mesh, ax=ax, label=label, extend="both" if statistic != "std" else "max",
                           pad=0.02)
    return ax
