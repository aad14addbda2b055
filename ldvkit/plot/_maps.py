"""Paper-style matplotlib figures: surface maps, spectra maps, pulse energy, traces, inventory.

Every function draws on a given :class:`matplotlib.axes.Axes` (or makes a figure when
``ax`` is None) and returns the Axes, so figures compose into multi-panel layouts.  Figures
are built with :class:`matplotlib.figure.Figure` directly (no pyplot state, Agg canvas), so
they are safe in worker processes and never open windows.  Axes carry units; colour maps
carry colour bars; time is shown in ms.

Use :func:`paper_style` around figure construction for print-size fonts, and
:func:`figure_png` to render a figure to PNG bytes.

Examples
--------
A simulated R1 chain's surface map, as in the paper's Fig. 2:

>>> import sim
>>> from ldvkit import SurfaceMap, plot
>>> m = SurfaceMap.from_result(sim.simulate(sim.paper_chain("R1"), t_end=1.5e-3))   # doctest: +SKIP
>>> with plot.paper_style():                                                       # doctest: +SKIP
...     fig = plot.new_figure(4.8, 3.0)
...     plot.surface_map(m, ax=fig.add_subplot())
...     png = plot.figure_png(fig)
>>> png[:4]                                                                        # doctest: +SKIP
b'\x89PNG'
"""
from __future__ import annotations

import contextlib
import io

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from .defaults import DPI

__all__ = ["PAPER_STYLE", "paper_style", "new_figure", "figure_png", "surface_map", "spectrum_map",
           "energy", "traces", "repetition_overlay", "repetition_residuals", "impact_offsets", "striker_velocities", "inventory",
           "pulse_speed_profile", "heavy_light_triplet", "STATUS_CODES", "notebook_axes", "power_top",
           "spectrum_line", "width_histogram", "speed_force"]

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

#: Codes of :func:`inventory`'s status grid.
STATUS_CODES = {"missing": 0, "ok": 1, "rejected": 2}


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


_PI_QUARTERS = {0: "0", 1: r"$\pi/4$", 2: r"$\pi/2$", 3: r"$3\pi/4$", 4: r"$\pi$", 5: r"$5\pi/4$",
                6: r"$3\pi/2$", 7: r"$7\pi/4$", 8: r"$2\pi$"}


def _pi_ticks(axis, top):
    """Ticks every pi/4 from 0 to `top` on `axis` (a wavenumber axis), labelled in multiples of pi."""
    ticks = np.arange(0, top + 1e-9, np.pi / 4)
    axis.set_ticks(ticks, [_PI_QUARTERS.get(int(round(v / (np.pi / 4))), f"{v:.2f}") for v in ticks])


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


#: Time columns a surface-map image keeps at most: longer maps are averaged in bins of whole samples before
#: drawing (a ~900 px figure shows no more, and the renderer's resampling of a 300 x 40,000 image needs GBs).
MAX_IMAGE_COLUMNS = 4000

#: Elements of ``v`` (n_rep x n_p x columns) a statistic over repetitions is computed on at once: the map is
#: walked in blocks of time columns, so the temporaries of :func:`ldvkit._stats.nan_stats` (a few copies of
#: the block) stay near 4 MB each, whatever the map's size.
BLOCK_ELEMENTS = 1 << 19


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
    """Slices of the first ``n_cols`` time columns, whole bins of ``k`` each, ~:data:`BLOCK_ELEMENTS` of
    ``smap.v`` per block."""
    per_col = max(1, smap.n_rep * smap.n_p)
    width = max(k, (BLOCK_ELEMENTS // per_col) // k * k)
    return [slice(a, min(a + width, n_cols)) for a in range(0, n_cols, width)]


def _statistic_block(smap, statistic, cols):
    """``statistic`` over repetitions (as :func:`surface_map`) of the time columns ``cols`` (a slice),
    (n_p, n_cols) float64; equal, element for element, to the same columns of the whole map's statistic
    (:func:`ldvkit._stats.nan_stats` works per element)."""
    from ._stats import nan_stats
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

    Memory: the map is walked in blocks of time columns (:data:`BLOCK_ELEMENTS`), so besides the result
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


def energy(t, mean, std=None, n=None, ax=None, *, sim_t=None, sim_energy=None, n_bars=30,
           label="measured", sim_label="simulation"):
    """Leading-pulse energy over time, normalized by E0, with error bars over repetitions.

    Parameters
    ----------
    t : ndarray, shape (n_t,), s
    mean, std : ndarray, shape (n_t,), 1 (E / E0); NaN where undefined
    n : ndarray of int, shape (n_t,), optional
        Contributing repetitions per time (shown in the legend as its range). Error bars only where
        ``n >= 2``; times with ``n == 1`` are drawn as a separate dotted line, without a bar.
    sim_t, sim_energy : ndarray, optional
        The simulated curve (s, E / E0), drawn as a solid line.
    n_bars : int
        Number of error bars drawn, evenly spread over the defined times (a bar on every sample
        would hide the curve).

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    t = _ms(t)
    mean = np.asarray(mean, dtype=float)
    ok = np.isfinite(mean)
    lab = label
    single = np.zeros(mean.shape, dtype=bool)
    if n is not None:
        nn_all = np.asarray(n)
        # a time resting on one repetition has no spread: drawn apart, dotted, never with an error bar
        single = ok & (nn_all < 2)
        if single.any() and (ok & ~single).any():
            ax.plot(t, np.where(single, mean, np.nan), color=MEASURED, ls=":", lw=0.9,
                    label="one repetition (no error bar)")
            ok = ok & ~single
        nn = nn_all[ok]
        if nn.size and nn.min() == nn.max():
            lab += f" (n = {int(nn.min())})"
        elif nn.size:
            # where n drops: the last time every contributing repetition is there (the quoted E/E0's time)
            full = t[ok][nn == nn.max()]
            lab += f" (n = {int(nn.min())}-{int(nn.max())}; n = {int(nn.max())} up to {full[-1]:.3g} ms)"
    ax.plot(t, np.where(ok, mean, np.nan), color=MEASURED, ls="--", label=lab)
    if std is not None and ok.any():
        std = np.asarray(std, dtype=float)
        idx = np.flatnonzero(ok & np.isfinite(std) & ~single)
        if idx.size:
            pick = idx[np.unique(np.linspace(0, idx.size - 1, min(n_bars, idx.size)).round().astype(int))]
            ax.errorbar(t[pick], mean[pick], yerr=std[pick], fmt="o", ms=2.5, color=MEASURED, capsize=2,
                        elinewidth=0.8, label="± 1 s.d. over repetitions")
    if sim_t is not None and sim_energy is not None:
        ax.plot(_ms(sim_t), sim_energy, color=SIM_HEAVY, label=sim_label)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(r"leading-pulse energy $E/E_0$")
    vals = mean[np.isfinite(mean)]
    top = max(1.1, float(np.nanmax(vals)) * 1.1) if vals.size else 1.1
    ax.set_ylim(0, top)
    ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
    ax.legend(loc="best")
    return ax


def traces(t, curves, ax=None, *, ylabel="velocity (m/s)", t_window=None):
    """Overlay velocity traces; ``curves`` is a list of dicts ``{v, label, color, ls, band}``.

    ``band`` (optional, same shape as ``v``) is drawn as a shaded +-band (e.g. one s.d.).
    Returns the Axes.
    """
    ax = _ax(ax)
    tm = _ms(t)
    for c in curves:
        v = np.asarray(c["v"], dtype=float)
        tt = _ms(c["t"]) if "t" in c else tm
        ax.plot(tt, v, color=c.get("color"), ls=c.get("ls", "-"), lw=c.get("lw", 1.2), label=c.get("label"))
        if c.get("band") is not None:
            b = np.asarray(c["band"], dtype=float)
            ax.fill_between(tt, v - b, v + b, color=c.get("color"), alpha=0.2, lw=0)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(ylabel)
    if t_window is not None:
        _window_limits(ax, t_window, [(_ms(c["t"]) if "t" in c else tm, c["v"], c.get("band")) for c in curves])
    return ax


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


def repetition_overlay(smap, particle, ax=None, *, t_window=None):
    """All repetitions of one particle's aligned trace overlaid, with their mean (alignment check)."""
    ax = _ax(ax)
    i = int(np.flatnonzero(smap.particles == particle)[0])
    tm = _ms(smap.t)
    n = 0
    for r in range(smap.n_rep):
        v = smap.v[r, i]
        if np.all(np.isnan(v)):
            continue
        ax.plot(tm, v, lw=0.8, alpha=0.8, label=f"rep. {int(smap.repetitions[r])}")
        n += 1
    if n > 1:
        ax.plot(tm, smap.mean()[i], color="k", lw=1.0, ls="--", label="mean")
    kind = "heavy" if smap.heavy[i] else "light"
    ax.set_title(f"particle {int(particle)} ({kind}), n = {n}")
    ax.set_xlabel("time after impact (ms)")
    ax.set_ylabel("velocity (m/s)")
    if t_window is not None:
        _window_limits(ax, t_window, [(tm, smap.v[r, i], None) for r in range(smap.n_rep)])
    return ax


def repetition_residuals(smap, particle, ax=None, *, t_window=None):
    """Each repetition minus the mean over repetitions, for one particle (m/s): misalignment shows
    as a derivative-shaped residual at the pulse, noise as a flat band."""
    ax = _ax(ax)
    i = int(np.flatnonzero(smap.particles == particle)[0])
    tm = _ms(smap.t)
    mean = smap.mean()[i]
    series = []
    for r in range(smap.n_rep):
        v = smap.v[r, i]
        if np.all(np.isnan(v)):
            continue
        ax.plot(tm, v - mean, lw=0.8, alpha=0.8)
        series.append((tm, v - mean, None))
    ax.axhline(0, color="0.5", lw=0.6)
    ax.set_xlabel("time after impact (ms)")
    ax.set_ylabel("repetition - mean (m/s)")
    if t_window is not None and series:
        _window_limits(ax, t_window, series)
    return ax


def impact_offsets(particle, impact_time_s, ok, ax=None, *, repetition=None):
    """Impact moment of each shot on its file's own time axis (us) versus particle.

    Parameters
    ----------
    particle : ndarray of int, shape (n_shots,)
    impact_time_s : ndarray, shape (n_shots,), s; NaN where not found
    ok : ndarray of bool, shape (n_shots,)
    repetition : ndarray of int, optional (colours)
    """
    ax = _ax(ax)
    p = np.asarray(particle, dtype=float)
    ti = np.asarray(impact_time_s, dtype=float) * 1e6
    ok = np.asarray(ok, dtype=bool)
    c = None if repetition is None else np.asarray(repetition, dtype=float)
    kw = {}
    if c is not None and ok.any():
        lo, hi = int(np.nanmin(c[ok])), int(np.nanmax(c[ok]))
        kw = {"c": c[ok], "cmap": mpl.colormaps["tab10"].resampled(max(hi - lo + 1, 1)) if hi - lo < 10
              else "viridis", "vmin": lo - 0.5, "vmax": hi + 0.5}
    sc = ax.scatter(p[ok], ti[ok], s=14, label="ok", zorder=3, **kw)
    bad = ~ok & np.isfinite(ti)
    if bad.any():
        ax.scatter(p[bad], ti[bad], marker="x", color="k", s=20, label="rejected", zorder=4)
    ax.set_xlabel("particle number")
    _integer_axis(ax.xaxis)
    ax.set_ylabel(r"impact moment on file axis ($\mu$s)")
    if kw:
        cb = ax.figure.colorbar(sc, ax=ax, label="repetition", pad=0.02)
        if kw["vmax"] - kw["vmin"] <= 10:
            cb.set_ticks(np.arange(kw["vmin"] + 0.5, kw["vmax"]))
    if bad.any():
        ax.legend(loc="best")
    return ax


def striker_velocities(particle, velocity_m_s, ok, ax=None, *, nominal=None):
    """Striker velocity of each shot versus particle, with the nominal value as a line."""
    ax = _ax(ax)
    p = np.asarray(particle, dtype=float)
    v = np.asarray(velocity_m_s, dtype=float)
    ok = np.asarray(ok, dtype=bool)
    ax.plot(p[ok], v[ok], "o", ms=3.5, color=SIM_HEAVY, label="ok shots")
    bad = ~ok & np.isfinite(v)
    if bad.any():
        ax.plot(p[bad], v[bad], "x", color="k", label="rejected")
    if nominal is not None:
        ax.axhline(nominal, color="0.4", ls=":", lw=0.8, label=f"nominal {nominal:.3g} m/s")
    ax.set_xlabel("particle number")
    _integer_axis(ax.xaxis)
    ax.set_ylabel("striker velocity (m/s)")
    ax.legend(loc="best")
    return ax


def inventory(particles, repetitions, status, ax=None):
    """Grid of shots: particle (x) by repetition (y), coloured ok / rejected / missing.

    ``status`` is an int array (n_rep, n_p) of :data:`STATUS_CODES`.
    """
    ax = _ax(ax)
    status = np.asarray(status, dtype=int)
    cmap = ListedColormap(["#e6e6e6", "#3c8d4f", "#c0392b"])
    ax.pcolormesh(_edges(particles), _edges(repetitions), status, cmap=cmap, vmin=-0.5, vmax=2.5,
                  edgecolors="white", linewidth=0.5)
    ax.set_xlabel("particle number")
    _integer_axis(ax.xaxis)
    ax.set_ylabel("repetition")
    ax.set_yticks(np.asarray(repetitions))
    ax.legend(handles=[Patch(color="#3c8d4f", label="ok"), Patch(color="#c0392b", label="rejected"),
                       Patch(color="#e6e6e6", label="missing")], loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return ax


def pulse_speed_profile(particle, speed_m_s, ax=None, *, fitted=None, sim_particle=None, sim_speed_m_s=None,
                        sim_fitted=None, law_particle=None, law_speed_m_s=None, law_label="Nesterenko (heavy beads)"):
    """Leading-pulse speed versus particle (measured markers, simulation line, fitted speeds; a reference law's
    speed per particle dotted, e.g. Nesterenko's at the local peak force)."""
    ax = _ax(ax)
    p = np.asarray(particle, dtype=float)
    s = np.asarray(speed_m_s, dtype=float)
    ax.plot(p, s, "o", ms=3.5, color=MEASURED, label="measured")
    if fitted is not None and np.isfinite(fitted):
        ax.axhline(fitted, color=MEASURED, ls="--", lw=0.9, label=f"measured fit {fitted:.0f} m/s")
    if sim_particle is not None and sim_speed_m_s is not None:
        ax.plot(sim_particle, sim_speed_m_s, "-", color=SIM_HEAVY, label="simulation")
    if sim_fitted is not None and np.isfinite(sim_fitted):
        ax.axhline(sim_fitted, color=SIM_HEAVY, ls=":", lw=0.9, label=f"simulation fit {sim_fitted:.0f} m/s")
    if law_particle is not None and law_speed_m_s is not None:
        ax.plot(law_particle, law_speed_m_s, ":", color="k", lw=1.0, label=law_label)
    ax.set_xlabel("particle number")
    _integer_axis(ax.xaxis)
    ax.set_ylabel("leading-pulse speed (m/s)")
    finite = s[np.isfinite(s)]
    if finite.size:
        lo, hi = np.percentile(finite, [2, 98])
        pad = 0.3 * (hi - lo) + 0.05 * abs(hi)
        ax.set_ylim(max(0.0, lo - pad), hi + pad)
    ax.legend(loc="best")
    return ax


def heavy_light_triplet(smap, first, axes, *, sim_map=None, t_window=None):
    """Measured vs numerical velocity of particles ``first, first+1, first+2`` (the paper's insets).

    Measured: mean over repetitions, dashed red with a +-1 s.d. band; numerical: solid blue for
    heavy and green for light particles.  ``axes`` is a sequence of three Axes.
    """
    for k, ax in enumerate(axes):
        p = first + k
        i = int(np.flatnonzero(smap.particles == p)[0])
        heavy = bool(smap.heavy[i])
        curves = []
        if sim_map is not None and p in set(int(x) for x in sim_map.particles):
            j = int(np.flatnonzero(sim_map.particles == p)[0])
            curves.append({"t": sim_map.t, "v": sim_map.mean()[j], "color": SIM_HEAVY if heavy else SIM_LIGHT,
                           "label": "numerical"})
        sd = smap.std(ddof=1)[i] if smap.n_rep > 1 else None
        curves.append({"t": smap.t, "v": smap.mean()[i], "color": MEASURED, "ls": "--", "band": sd,
                       "label": "measured" + (" (mean ± s.d.)" if sd is not None else "")})
        traces(smap.t, curves, ax=ax, t_window=t_window)
        ax.set_title(f"particle {p} ({'heavy' if heavy else 'light'})", loc="left", fontsize=8, pad=2)
        if k < len(axes) - 1:
            ax.set_xlabel("")
        if k == 0:
            ax.legend(loc="upper right")
    return axes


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
    import matplotlib.pyplot as plt    # here: only a notebook or a script asks for a pyplot figure
    return plt.figure(figsize=(width_in, height_in), layout="constrained").add_subplot()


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


def speed_force(F_m, V, ax=None, *, exponent=None, prefactor=None, nesterenko=None):
    """Pulse speed against peak force on log-log axes, with a fitted power law ``V = a F_m^b``.

    Parameters
    ----------
    F_m : ndarray, N
    V : ndarray, m/s
    exponent, prefactor : float, optional
        The fit (``b`` and ``a``, m/s per N^b), drawn as a line over the points' force range.
    nesterenko : callable, optional
        ``nesterenko(F_m) -> V`` (m/s), drawn dotted (e.g. the long-wavelength law of the chain).

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    F = np.asarray(F_m, dtype=float)
    v = np.asarray(V, dtype=float)
    ok = np.isfinite(F) & np.isfinite(v) & (F > 0) & (v > 0)
    ax.loglog(F[ok], v[ok], "o", ms=3.5, color=MEASURED, label="points")
    if ok.any():
        ff = np.geomspace(F[ok].min(), F[ok].max(), 50)
        if exponent is not None and prefactor is not None and np.isfinite(exponent):
            ax.loglog(ff, prefactor * ff ** exponent, "-", color=SIM_HEAVY, label=f"fit: exponent {exponent:.3f}")
        if nesterenko is not None:
            ax.loglog(ff, nesterenko(ff), ":", color="k", label="Nesterenko")
    ax.set_xlabel(r"peak force $F_m$ (N)")
    ax.set_ylabel("pulse speed (m/s)")
    ax.legend(loc="best")
    return ax
