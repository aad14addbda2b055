"""Spectra: frequency-wavenumber and power maps, spectrum lines, anti-resonance widths."""
from __future__ import annotations

import numpy as np

from ._axes import (MEASURED, SIM_HEAVY, _ax, _edges, _uniform, _mesh_edges, _rows_within, _cmap,
                    _integer_axis, _finite_range)

__all__ = ["spectrum_map", "power_top", "spectrum_line", "width_histogram"]


_PI_QUARTERS = {0: "0", 1: r"$\pi/4$", 2: r"$\pi/2$", 3: r"$3\pi/4$", 4: r"$\pi$", 5: r"$5\pi/4$",
                6: r"$3\pi/2$", 7: r"$7\pi/4$", 8: r"$2\pi$"}


def _pi_ticks(axis, top):
    """Ticks every pi/4 from 0 to `top` on `axis` (a wavenumber axis), labelled in multiples of pi."""
    ticks = np.arange(0, top + 1e-9, np.pi / 4)
    axis.set_ticks(ticks, [_PI_QUARTERS.get(int(round(v / (np.pi / 4))), f"{v:.2f}") for v in ticks])


def spectrum_map(x, y, z, ax=None, *, xlabel, ylabel, clabel="power (dB re max)", log=True,
                 dynamic_range_db=60.0, cmap="magma", colorbar=True, title=None, ylim=None, yticks_pi=False):
    """A spectrum as a colour map: ``z[i, j]`` at ``x[j]`` (columns) and ``y[i]`` (rows).

    Parameters
    ----------
    x : ndarray, shape (n_x,)
        Centres along the horizontal axis (e.g. particle number or time in ms).
    y : ndarray, shape (n_y,)
        Centres along the vertical axis (e.g. frequency in kHz or wavenumber in rad/particle).
    z : ndarray, shape (n_y, n_x)
        Non-negative spectral amplitude or power.
    log : bool
        Show ``10 log10(z / max)`` (dB), clipped at ``-dynamic_range_db``.
    yticks_pi : bool
        Label the vertical axis in multiples of pi/4 (wavenumbers).

    Returns
    -------
    Axes

    Notes
    -----
    Memory: with ``ylim``, only the rows that show (one more each side) are copied and drawn; the dB
    conversion is done in place on that one copy. The colour scale still comes from all of ``z``.
    """
    ax = _ax(ax)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    if z.shape != (y.size, x.size):
        raise ValueError(f"z has shape {z.shape}, expected ({y.size}, {x.size}) = (len(y), len(x))")
    xe, ye = _edges(x), _edges(y)
    uniform = _uniform(x) and _uniform(y)
    # only the rows inside ylim are drawn: the others are dropped before any copy (the colour scale, dB re
    # the maximum or percentiles, is still taken over all of z)
    rows = _rows_within(ye, ylim)
    if log:
        zmax = np.nanmax(z) if np.any(np.isfinite(z)) else 1.0
        vmin, vmax = -float(dynamic_range_db), 0.0
        zz = np.maximum(z[rows], 0)           # the one copy: of the drawn rows, then in place
        with np.errstate(divide="ignore", invalid="ignore"):
            zz /= zmax if zmax > 0 else 1.0
            np.log10(zz, out=zz)
        zz *= 10.0
        zz[np.isneginf(zz)] = vmin
    else:
        zz = z[rows]
        vmin, vmax = _finite_range(z, 0.0, 99.8)
    mesh = _mesh_edges(ax, xe, ye[rows.start:rows.stop + 1], zz, uniform, cmap=_cmap(cmap), vmin=vmin, vmax=vmax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    if yticks_pi:
        _pi_ticks(ax.yaxis, ax.get_ylim()[1])
    if title:
        ax.set_title(title)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=clabel if log else clabel.replace(" (dB re max)", ""), pad=0.02)
    return ax


def power_top(f, P, fraction=0.999, floor=None):
    """Upper limit of a spectrum's axis: the value of ``f`` below which ``fraction`` of the power summed
    over the rows of ``P`` (n_rows, n_f) lies, times 1.2, at least ``floor`` and at most ``f[-1]``
    (the report's frequency-map rule)."""
    f = np.asarray(f, dtype=float)
    c = np.cumsum(np.nansum(np.nan_to_num(np.asarray(P, dtype=float)), axis=0))
    if c.size == 0 or not c[-1] > 0:
        return float(f[-1])
    top = 1.2 * float(f[min(int(np.searchsorted(c, fraction * c[-1])), c.size - 1)])
    if floor is not None:
        top = max(float(floor), top)
    return min(float(f[-1]), top)


def spectrum_line(x, power, ax=None, *, xlabel, ylabel="power (dB re max)", label=None, dynamic_range_db=60.0,
                  xlim=None, xticks_pi=False, color=None):
    """One spectrum as a line, ``10 log10(power / max)`` (dB) clipped at ``-dynamic_range_db``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Frequency (e.g. kHz) or wavenumber (rad/particle).
    power : ndarray, shape (n,)
        Non-negative power.
    xticks_pi : bool
        Label the horizontal axis in multiples of pi/4 (wavenumbers).

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    x = np.asarray(x, dtype=float)
    p = np.maximum(np.asarray(power, dtype=float), 0.0)
    top = np.nanmax(p) if np.any(np.isfinite(p)) else 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        db = 10.0 * np.log10(p / (top if top > 0 else 1.0))
    db = np.maximum(db, -float(dynamic_range_db))
    ax.plot(x, db, color=color if color is not None else SIM_HEAVY, lw=1.0, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(-float(dynamic_range_db) - 2.0, 2.0)
    if xlim is not None:
        ax.set_xlim(*xlim)
    if xticks_pi:
        _pi_ticks(ax.xaxis, ax.get_xlim()[1])
    if label:
        ax.legend(loc="best")
    return ax


def width_histogram(widths, ax=None, *, mean=None, std=None, label="measured"):
    """Histogram of solitary-wave widths (the n + 1 rule, particles) over the frames counted.

    Parameters
    ----------
    widths : ndarray
        Widths per frame, particles (NaN frames are not counted).
    mean, std : float, particles, optional
        Drawn as a line and a shaded +-1 s.d. band.

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    w = np.asarray(widths, dtype=float).ravel()
    w = w[np.isfinite(w)]
    if w.size:
        lo, hi = np.floor(w.min()) - 0.5, np.ceil(w.max()) + 0.5
        ax.hist(w, bins=np.arange(lo, hi + 1.0, 1.0), color=MEASURED, alpha=0.6, label=f"{label} ({w.size} frames)")
    if mean is not None and np.isfinite(mean):
        ax.axvline(mean, color="k", lw=1.0, label=f"mean {mean:.2f}" + (f" ± {std:.2f}" if std is not None
                                                                           and np.isfinite(std) else ""))
        if std is not None and np.isfinite(std):
            ax.axvspan(mean - std, mean + std, color="0.5", alpha=0.15, lw=0)
    ax.set_xlabel("solitary-wave width (particles, n + 1 rule)")
    ax.set_ylabel("frames")
    _integer_axis(ax.xaxis)
    ax.legend(loc="best")
    return ax
