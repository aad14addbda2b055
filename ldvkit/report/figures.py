"""The report's figures: one top-level function per PNG, rendered serially or in a process pool.

Each ``fig_*`` function takes plain data (arrays, dicts, :class:`~ldvkit.surface.SurfaceMap`;
all picklable) and returns a :class:`matplotlib.figure.Figure` built with :mod:`ldvkit.plot`.
:func:`render_all` turns a list of :class:`FigureTask` into PNG bytes, in worker processes
when ``jobs > 1``.
"""
from __future__ import annotations

import contextlib
import gc
import io as _io
from concurrent.futures import as_completed
from dataclasses import dataclass, field

import numpy as np

from .. import plot
from .._pool import use_pool
from ..defaults import DPI as _DEFAULT_DPI

__all__ = ["FigureTask", "render_all", "render_one", "task_bytes", "LOCAL_TASK_BYTES", "FIGURE_FUNCTIONS"]

#: Default resolution of the report's PNGs, dots per inch (:data:`ldvkit.defaults.DPI`).
DPI = _DEFAULT_DPI


@dataclass
class FigureTask:
    """One figure to render: ``name`` (file stem), ``kind`` (a key of :data:`FIGURE_FUNCTIONS`),
    keyword arguments, and the caption shown under it in the page."""

    name: str
    kind: str
    kwargs: dict = field(default_factory=dict)
    caption: str = ""
    section: str = ""


def fig_inventory(particles, repetitions, status):
    fig = plot.new_figure(6.8, 0.9 + 0.28 * len(repetitions))
    plot.inventory(particles, repetitions, status, ax=fig.add_subplot())
    return fig


def fig_alignment(particle, repetition, impact_time_s, striker_velocity_m_s, ok, nominal):
    fig = plot.new_figure(6.8, 2.6)
    a, b = fig.subplots(1, 2)
    plot.impact_offsets(particle, impact_time_s, ok, ax=a, repetition=repetition)
    plot.striker_velocities(particle, striker_velocity_m_s, ok, ax=b, v0_nominal=nominal)
    a.set_title("impact moment found on each file's time axis")
    b.set_title("striker velocity of each shot")
    return fig


def fig_overlay(smap, particles, t_windows):
    n = len(particles)
    fig = plot.new_figure(6.8, 4.0)
    axes = fig.subplots(2, n, squeeze=False, sharex="col")
    for k, (p, tw) in enumerate(zip(particles, t_windows)):
        plot.repetition_overlay(smap, p, ax=axes[0, k], t_window=tw)
        axes[0, k].set_xlabel("")
        plot.repetition_residuals(smap, p, ax=axes[1, k], t_window=tw)
        if k:
            axes[0, k].set_ylabel("")
            axes[1, k].set_ylabel("")
    axes[0, 0].legend(loc="upper right", fontsize=6)
    return fig


def fig_surface(smap, sim_map=None, t_max=None):
    """Measured (and simulated) surface maps on one colour scale.

    Memory: neither map's mean over repetitions is formed whole; the images are binned block by block
    (:func:`ldvkit.plot.surface_image`) and the colour scale needs one buffer of the measured mean's
    finite values (:func:`ldvkit.plot.surface_percentile`, at most the map's size over its repetitions).
    """
    panels = [(smap, "measured (mean over repetitions)")]
    if sim_map is not None:
        panels.append((sim_map, "simulation (same chain, nominal impact)"))
    fig = plot.new_figure(6.8 if len(panels) > 1 else 4.8, 3.0)
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    # one colour scale: the measured mean's 99.9th percentile (NaN when nothing is finite)
    vmax = plot.surface_percentile(smap, 99.9)
    for ax, (m, title) in zip(axes, panels):
        plot.surface_map(m, ax=ax, title=title, vmax=vmax if vmax and vmax > 0 else None, t_max=t_max)
    return fig


def fig_spectra(panels, ncols=None):
    """``panels``: list of dicts with plot.spectrum_map arguments (x, y, z, xlabel, ylabel, title, ...)."""
    n = len(panels)
    ncols = ncols or min(n, 3)
    nrows = int(np.ceil(n / ncols))
    fig = plot.new_figure(6.8 if ncols > 1 else 4.5, 2.5 * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    # panels in dB share one colour scale, so one colour bar serves them all
    shared = all(kw.get("log", True) for kw in panels) and \
        len({kw.get("dynamic_range_db", 60.0) for kw in panels}) == 1
    for ax, kw in zip(axes, panels):
        plot.spectrum_map(ax=ax, **{**kw, "colorbar": not shared and kw.get("colorbar", True)})
        if shared and ax not in axes[::ncols]:
            ax.set_ylabel("")
    for ax in axes[n:]:
        ax.set_visible(False)
    if shared:
        fig.colorbar(axes[0].images[0] if axes[0].images else axes[0].collections[0], ax=list(axes[:n]),
                     label=panels[0].get("clabel", "power (dB re max)"), pad=0.02, shrink=0.9)
    return fig


def fig_energy(t, mean, std, n, sim_t=None, sim_energy=None, fit_t=None, fit_energy=None, fit_label=None):
    fig = plot.new_figure(4.8, 3.0)
    ax = fig.add_subplot()
    plot.energy(t, mean, std, n, ax=ax, sim_t=sim_t, sim_energy=sim_energy)
    if fit_t is not None:              # ldvkit report --fit LAW
        ax.plot(np.asarray(fit_t) * 1e3, fit_energy, color="black", ls=":", lw=1.0, label=fit_label)
        ax.legend(loc="best")
    return fig


def fig_speed(particle, speed_m_s, fitted, sim_particle=None, sim_speed_m_s=None, sim_fitted=None,
              law_particle=None, law_speed_m_s=None):
    fig = plot.new_figure(4.8, 3.0)
    plot.pulse_speed_profile(particle, speed_m_s, ax=fig.add_subplot(), fitted=fitted, sim_particle=sim_particle,
                             sim_speed_m_s=sim_speed_m_s, sim_fitted=sim_fitted, law_particle=law_particle,
                             law_speed_m_s=law_speed_m_s)
    return fig


def fig_triplet(smap, first, sim_map=None, t_window=None, fit_map=None, fit_label=None):
    fig = plot.new_figure(4.8, 4.6)
    axes = fig.subplots(3, 1, sharex=True)
    plot.heavy_light_triplet(smap, first, axes, sim_map=sim_map, t_window=t_window)
    if fit_map is not None:            # ldvkit report --fit LAW: the fitted model beside the lossless one
        for k, ax in enumerate(axes):
            j = np.flatnonzero(fit_map.particles == first + k)
            if j.size:
                ax.plot(fit_map.t * 1e3, fit_map.v[0, j[0]], color="black", ls=":", lw=1.0, label=fit_label)
        axes[0].legend(loc="upper right")
    return fig


FIGURE_FUNCTIONS = {
    "inventory": fig_inventory,
    "alignment": fig_alignment,
    "overlay": fig_overlay,
    "surface": fig_surface,
    "spectra": fig_spectra,
    "energy": fig_energy,
    "speed": fig_speed,
    "triplet": fig_triplet,
}


#: Figure file formats the report writes (PNG always: the page embeds it; SVG and PDF for papers).
FORMATS = ("png", "svg", "pdf")


def render_one(task: FigureTask, dpi: float = DPI) -> bytes:
    """Build ``task``'s figure in the paper style and return its PNG bytes (:func:`render_formats`)."""
    return render_formats(task, dpi, ("png",))["png"]


def render_formats(task: FigureTask, dpi: float = DPI, formats=("png",)) -> dict:
    """Build ``task``'s figure once and return ``{format: bytes}`` for each of `formats` (:data:`FORMATS`).

    Memory: the figure is cleared once rendered, so nothing of its data outlives the call (only the
    files' bytes are kept)."""
    try:
        func = FIGURE_FUNCTIONS[task.kind]
    except KeyError:
        raise ValueError(f"Unknown figure kind: {task.kind!r}; use one of {sorted(FIGURE_FUNCTIONS)}") from None
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ValueError(f"Unknown figure format(s) {bad}; use {list(FORMATS)}")
    with plot.paper_style():
        fig = func(**task.kwargs)
        try:
            out = {}
            for fmt in formats:
                if fmt == "png":
                    out[fmt] = plot.figure_png(fig, dpi=dpi)
                else:
                    buf = _io.BytesIO()
                    # (no creation date in the metadata: the same figure gives the same bytes)
                    fig.savefig(buf, format=fmt, dpi=dpi,
                                metadata={"Creator": "ldvkit"} if fmt == "pdf" else {"Date": None})
                    out[fmt] = buf.getvalue()
            return out
        finally:
            # a Figure is a web of reference cycles (figure <-> axes <-> artists <-> canvas) that only the
            # cyclic collector frees: clear it and collect now, so its images' data and caches (GBs on big
            # maps) are gone before the next figure is built
            fig.clear()
            del fig
            gc.collect()


def _render_worker(args):
    task, dpi, formats = args
    return task.name, render_formats(task, dpi, formats)


def warm_up():
    """Load fonts and draw one small figure, so forked workers inherit a ready matplotlib."""
    with plot.paper_style():
        fig = plot.new_figure(1, 1, dpi=20)
        ax = fig.add_subplot()
        ax.set_xlabel("time (ms)")
        ax.set_title(r"$\pi/2$")
        plot.figure_png(fig)


#: A task whose arrays exceed this many bytes is rendered in this process, not in a worker: sending it
#: would pickle a copy (in this process, then in the worker) of data that drawing only reads.
LOCAL_TASK_BYTES = 16 * 2 ** 20


def task_bytes(task: FigureTask) -> int:
    """Bytes of the arrays (and maps' velocities) a task's arguments hold, through nested lists and dicts."""
    def size(x, depth=0):
        if isinstance(x, np.ndarray):
            return x.nbytes
        v = getattr(x, "v", None)
        if isinstance(v, np.ndarray):
            return v.nbytes
        if depth < 4 and isinstance(x, dict):
            return sum(size(y, depth + 1) for y in x.values())
        if depth < 4 and isinstance(x, (list, tuple)):
            return sum(size(y, depth + 1) for y in x)
        return 0
    return size(task.kwargs)


def render_all(tasks, *, jobs: int = 1, dpi: float = DPI, progress: bool = False, executor=None,
               formats=("png",), vector=None) -> dict:
    """Render every task; returns ``{name: png_bytes}`` in task order.

    Parameters
    ----------
    tasks : list of FigureTask
    jobs : int
        Worker processes (1: render here, serially).
    dpi : float
    progress : bool
        Show a tqdm bar.
    executor : concurrent.futures.Executor, optional
        An existing pool to use instead of starting one.
    formats : sequence of str
        Formats to render (:data:`FORMATS`; PNG is always rendered).
    vector : dict, optional
        Filled with ``{name: {format: bytes}}`` for the formats other than PNG.

    Notes
    -----
    With workers, a task holding more than :data:`LOCAL_TASK_BYTES` of arrays (the surface maps of a
    big folder, many spectrum panels) is rendered here while the workers draw the others: pickling
    the whole map to a worker costs two copies of it for data that is only read (issue 9, scale).
    """
    from tqdm.auto import tqdm  # lazy: tqdm.auto probes for IPython; only the figure stage needs it
    formats = ("png",) + tuple(f for f in dict.fromkeys(formats) if f != "png")
    out = {}

    def keep(name, files):
        out[name] = files["png"]
        if vector is not None and len(files) > 1:
            vector[name] = {f: b for f, b in files.items() if f != "png"}

    bar = tqdm(total=len(tasks), desc="figures", unit="fig", disable=not progress, leave=False)
    try:
        if executor is None and jobs <= 1:
            for task in tasks:
                keep(task.name, render_formats(task, dpi, formats))
                bar.update()
        else:
            here = [t for t in tasks if task_bytes(t) > LOCAL_TASK_BYTES]
            sent = [t for t in tasks if task_bytes(t) <= LOCAL_TASK_BYTES]
            # the caller's executor, or a fork pool of our own (it shares the imported matplotlib/numpy and
            # ends with us); none when every task is drawn here
            with use_pool(jobs, executor) if sent else contextlib.nullcontext() as ex:
                futs = [ex.submit(_render_worker, (task, dpi, formats)) for task in sent]
                for task in here:                  # while the workers draw the others
                    keep(task.name, render_formats(task, dpi, formats))
                    bar.update()
                for f in as_completed(futs):
                    keep(*f.result())
                    bar.update()
    finally:
        bar.close()
    return {t.name: out[t.name] for t in tasks}
