"""Shared pieces of every ldvkit figure: the print style, pyplot-free figures, colours, axis helpers."""
from __future__ import annotations

import contextlib
import io

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..defaults import DPI

__all__ = ["PAPER_STYLE", "MEASURED", "SIM_HEAVY", "SIM_LIGHT", "paper_style", "new_figure", "figure_png",
           "notebook_axes"]


#: rcParams for print-size figures (a journal column is ~3.4 in, a page ~7 in wide).
PAPER_STYLE = {
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "axes.linewidth": 0.8,
    "lines.linewidth": 1.2,
    "legend.frameon": False,
    "mathtext.fontset": "dejavuserif",
    "font.family": "serif",
    "savefig.bbox": "standard",     # constrained layout sets the margins; "tight" would draw twice
    "image.interpolation": "nearest",
}


#: Colours used consistently: measurement red (dashed), simulation blue (heavy) / green (light).
MEASURED = "#c0392b"
SIM_HEAVY = "#1f4e9e"
SIM_LIGHT = "#2a9d3f"


@contextlib.contextmanager
def paper_style(**overrides):
    """Context in which new figures use :data:`PAPER_STYLE` (plus ``overrides``)."""
    with mpl.rc_context({**PAPER_STYLE, **overrides}):
        yield


def new_figure(width_in: float = 6.8, height_in: float = 3.0, dpi: float = DPI, **gridspec):
    """A :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot), constrained layout.

    Parameters
    ----------
    width_in, height_in : float, inches
    dpi : float, dots per inch of the PNG
    """
    fig = Figure(figsize=(width_in, height_in), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig, dpi: float | None = None) -> bytes:
    """Render ``fig`` to PNG bytes (Agg)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi if dpi is not None else fig.dpi,
                metadata={"Software": "ldvkit"})
    return buf.getvalue()


def _ax(ax, width_in=4.5, height_in=3.0):
    if ax is None:
        ax = new_figure(width_in, height_in).add_subplot()
    return ax


def _ms(t):
    return np.asarray(t, dtype=float) * 1e3


def _edges(c):
    """Cell edges (n+1) around centres ``c`` (n), for pcolormesh on uneven grids."""
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _uniform(c):
    c = np.asarray(c, dtype=float)
    if c.size < 3:
        return True
    d = np.diff(c)
    return bool(np.all(d > 0) and np.allclose(d, d[0], rtol=1e-6, atol=0))


def _mesh(ax, x, y, z, **kw):
    """Colour map of ``z`` (n_y, n_x) at centres ``x``, ``y``: ``imshow`` on uniform grids (fast, one
    image), ``pcolormesh`` otherwise. Returns the mappable."""
    return _mesh_edges(ax, _edges(x), _edges(y), z, _uniform(x) and _uniform(y), **kw)


def _mesh_edges(ax, xe, ye, z, uniform, **kw):
    """:func:`_mesh` given the cell edges (``uniform``: both grids evenly spaced)."""
    z = np.ma.masked_invalid(np.asarray(z, dtype=float), copy=False)    # imshow copies it anyway
    if uniform:
        # nearest-neighbour resampling of the data (not of its RGBA colours, matplotlib's choice when an
        # image is drawn smaller than its size): the same pixels, without an n_y x n_x x 4 float64 copy
        return ax.imshow(z, extent=(xe[0], xe[-1], ye[0], ye[-1]), origin="lower", aspect="auto",
                         interpolation="nearest", interpolation_stage="data", **kw)
    return ax.pcolormesh(xe, ye, z, shading="flat", rasterized=True, **kw)


def _rows_within(edges, lim):
    """The slice of rows (cells between ``edges``, increasing or decreasing) that overlap the interval
    ``lim`` (either order), one more row on each side; all rows when ``lim`` is None or nothing overlaps."""
    n = edges.size - 1
    if lim is None or n < 1:
        return slice(0, n)
    lo, hi = min(lim), max(lim)
    cell_lo, cell_hi = np.minimum(edges[:-1], edges[1:]), np.maximum(edges[:-1], edges[1:])
    hit = np.flatnonzero((cell_hi >= lo) & (cell_lo <= hi))
    if hit.size == 0:
        return slice(0, n)
    return slice(max(0, int(hit[0]) - 1), min(n, int(hit[-1]) + 2))


def _cmap(name):
    """The named colour map with missing data (NaN) drawn light grey."""
    base = mpl.colormaps[name] if isinstance(name, str) else name
    return base.with_extremes(bad="0.85")


def _integer_axis(axis):
    """Ticks at whole numbers only (particle numbers, repetitions)."""
    axis.set_major_locator(MaxNLocator(integer=True))


def _finite_range(z, lo_pct=0.5, hi_pct=99.5):
    z = np.asarray(z, dtype=float)
    z = z[np.isfinite(z)]
    if z.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(z, [lo_pct, hi_pct])
    if not hi > lo:
        hi = lo + (abs(lo) if lo else 1.0)
    return float(lo), float(hi)


def _window_limits(ax, t_window, series):
    """x limits to ``t_window`` (s) and y limits to the data inside it (plus 8 %)."""
    lo, hi = _ms(t_window)
    ax.set_xlim(lo, hi)
    ymin, ymax = np.inf, -np.inf
    for tt, v, band in series:
        tt = np.asarray(tt, dtype=float)
        v = np.asarray(v, dtype=float)
        sel = (tt >= lo) & (tt <= hi) & np.isfinite(v)
        if not sel.any():
            continue
        b = np.zeros_like(v) if band is None else np.nan_to_num(np.asarray(band, dtype=float))
        ymin = min(ymin, float(np.min(v[sel] - b[sel])))
        ymax = max(ymax, float(np.max(v[sel] + b[sel])))
    if np.isfinite(ymin) and ymax > ymin:
        pad = 0.08 * (ymax - ymin)
        ax.set_ylim(ymin - pad, ymax + pad)


# ---------------------------------------------------------------------------------------------------
# for the results' own ``.plot()`` methods (a notebook, a script, the docs' gallery)
# ---------------------------------------------------------------------------------------------------
def notebook_axes(ax=None, width_in=5.5, height_in=3.2):
    """``ax`` itself, or the Axes of a new :mod:`matplotlib.pyplot` figure (constrained layout).

    The results' ``.plot()`` methods (``SurfaceMap.plot``, ``EnergyCurve.plot``, ...) draw here: a pyplot
    figure is what Jupyter shows inline and what ``plt.show()`` / ``plt.savefig`` see, unlike the
    pyplot-free figures of :func:`new_figure` that the report renders in worker processes.

    Parameters
    ----------
    ax : matplotlib Axes, optional
    width_in, height_in : float, inches
        Size of the new figure.

    Returns
    -------
    Axes
    """
    if ax is not None:
        return ax
    # lazy: only a notebook or a script asks for a pyplot figure (import ldvkit.plot stays pyplot-free)
    import matplotlib.pyplot as plt
    return plt.figure(figsize=(width_in, height_in), layout="constrained").add_subplot()
