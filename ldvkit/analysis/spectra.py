"""Frequency and wavenumber spectra of particle velocities, with the heavy/light aliasing reading.

Frequency spectra are periodograms along time (``axis=-1``); wavenumber spectra are
periodograms along the chain at each time. Both run ``scipy.signal.periodogram`` (hence
``scipy.fft``) inside :func:`ldvkit.analysis._fft.fft_backend`, so pyFFTW does the transforms.

Wavenumbers are in radians per particle, as in the paper (supplement III): the mixed signal
(every particle, lattice constant one particle) spans ``[0, 2 pi)`` and is symmetric about
``pi``; a heavy or light sub-lattice (lattice constant two particles) spans ``[0, pi)`` and is
symmetric about ``pi/2``. For an alternating chain of touching beads the mean centre spacing is
the average heavy/light diameter ``d_avg``, so the paper's "wavenumber normalized by the
average diameter", ``2 pi d_avg / lambda``, is the same number; ``k / d_avg`` gives rad/m.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy  # lazy: scipy.signal (~1 s) loads on first use (scipy's lazy submodules), only for spectra

from ._fft import fft_backend
from ._passage import parabolic_vertex
from .._stats import nan_stats
from .._blocks import block_length
from ._errors import AnalysisError
from ._result import MapResult
from ._result import finite_range as _finite_range
from ._result import int_range as _int_range
from ._result import shape as _shape

__all__ = ["frequency_spectrum", "frequency_map", "wavenumber_spectrum", "wavenumber_map",
           "true_wavenumbers", "WavenumberReading", "SCALINGS", "MODES", "FrequencyMap", "WavenumberMap"]

#: Spectrum scalings (scipy.signal vocabulary).
SCALINGS = ("density", "spectrum")
#: Wavenumber modes.
MODES = ("mixed", "heavy", "light")


def _check_scaling(scaling):
    if scaling not in SCALINGS:
        raise ValueError(f"Unknown scaling: {scaling!r}; use 'density' or 'spectrum'")


def _check_mode(mode):
    if mode not in MODES:
        raise ValueError(f"Unknown mode: {mode!r}; use 'mixed', 'heavy' or 'light'")


def _periodogram(x, fs, window, nfft, detrend, scaling, axis, return_onesided):
    _check_scaling(scaling)
    x = np.asarray(x)
    if not np.issubdtype(x.dtype, np.floating):
        x = x.astype(float)
    if x.ndim == 0 or x.shape[axis] < 2:
        raise AnalysisError(f"need at least 2 samples along axis {axis}; got shape {x.shape}")
    if nfft is not None and (int(nfft) != nfft or nfft < x.shape[axis]):
        raise ValueError(f"nfft={nfft!r}; need an integer >= the {x.shape[axis]} samples along axis {axis}")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs={fs!r} Hz; need a finite value > 0")
    with fft_backend():
        try:
            return scipy.signal.periodogram(x, fs=fs, window=window, nfft=None if nfft is None else int(nfft),
                                            detrend=detrend, return_onesided=return_onesided,
                                            scaling=scaling, axis=axis)
        except ValueError as e:
            raise ValueError(f"periodogram failed (window={window!r}, detrend={detrend!r}): {e}") from e


def frequency_spectrum(x, fs=1.0, *, window="hann", nfft=None, scaling="density", axis=-1, detrend=False):
    """One-sided power spectrum of a velocity signal along time (a periodogram).

    Parameters
    ----------
    x : array_like, m/s
        Signal; time along ``axis``. NaN propagates into the spectrum of that trace.
    fs : float, Hz
        Sample rate.
    window : str or tuple or array_like
        Window, as :func:`scipy.signal.get_window` takes it (default ``"hann"``).
    nfft : int, optional
        FFT length (zero padding); default the number of samples.
    scaling : {"density", "spectrum"}
        ``"density"``: power spectral density, (m/s)^2/Hz; ``"spectrum"``: power spectrum,
        (m/s)^2 (a sine of amplitude A centred on a bin peaks at A^2/2).
    axis : int
        Time axis (default last, DESIGN.md).
    detrend : str or False
        ``"constant"``, ``"linear"`` or False (default: none).

    Returns
    -------
    f : ndarray, Hz
        Frequencies 0 .. fs/2.
    P : ndarray
        Spectrum, same shape as ``x`` with ``axis`` replaced by frequency; input float
        precision kept.

    Raises
    ------
    ValueError
        Unknown scaling or window, fewer than 2 samples, ``nfft`` shorter than the signal.

    Notes
    -----
    ``scipy.signal.periodogram`` evaluated with pyFFTW as the ``scipy.fft`` backend. The paper's
    frequency maps (Fig. 3a-c) are such spectra of each particle's velocity.

    Examples
    --------
    >>> import numpy as np
    >>> fs = 1e6; t = np.arange(20000) / fs
    >>> f, P = frequency_spectrum(0.2 * np.sin(2 * np.pi * 8e3 * t), fs, scaling="spectrum")
    >>> float(f[np.argmax(P)]), round(float(P.max()), 4)
    (8000.0, 0.02)
    """
    return _periodogram(x, float(fs), window, nfft, detrend, scaling, axis, True)


def _want_all(repetitions):
    """True for one spectrum per repetition, False for their mean; validates the option."""
    if repetitions not in ("mean", "all"):
        raise ValueError(f"Unknown repetitions: {repetitions!r}; use 'mean' or 'all'")
    return repetitions == "all"


class FrequencyMap(MapResult):
    """Result of :func:`frequency_map`: unpacks as ``f, P`` (as it always did).

    Attributes
    ----------
    f : ndarray, shape (n_f,), Hz
    P : ndarray, shape (n_p, n_f) or (n_rep, n_p, n_f)
        Power per particle (rows follow ``particles``); (m/s)^2/Hz or (m/s)^2 (``scaling``).
    particles : ndarray of int, shape (n_p,)
    repetitions : {"mean", "all"}
    scaling : {"density", "spectrum"}
    t_span_s : float, s
        Length of the record transformed (the resolution is about ``1 / t_span_s``).
    """

    _fields = ("f", "P")
    _extra = ("particles", "repetitions", "scaling", "t_span_s")

    def _mean_power(self):
        P = np.asarray(self.P, dtype=float)
        return _nanmean0(P) if P.ndim == 3 else P

    def __repr__(self):
        res = f", resolution {1e-3 / self.t_span_s:.3g} kHz" if self.t_span_s else ""
        return (f"FrequencyMap({_shape(self.P)} {self.scaling} ({self.repetitions} over repetitions), "
                f"particles {_int_range(self.particles)}, f 0..{self.f[-1] * 1e-3:.4g} kHz{res})")

    def plot(self, ax=None, *, mode="map", fmax_hz=None, **kw):
        """Draw the spectrum; returns the Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`).
        mode : {"map", "mean"}
            ``"map"``: particle versus frequency (the paper's Fig. 3a-c, :func:`ldvkit.plot.spectrum_map`);
            ``"mean"``: the power averaged over the particles, as a line (:func:`ldvkit.plot.spectrum_line`).
            With ``repetitions="all"`` the repetitions' power is averaged first.
        fmax_hz : float, Hz, optional
            Upper frequency shown (default: where 99.9 % of the power lies, times 1.2, at least 20 kHz,
            the report's rule).
        **kw
            Passed to the plot function (``dynamic_range_db``, ``title``, ``cmap``, ...).
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        P = self._mean_power()
        top = plot.power_top(self.f, P, floor=20e3) if fmax_hz is None else float(fmax_hz)
        if mode == "map":
            ax = plot.notebook_axes(ax)
            kw.setdefault("xlabel", "particle number")
            kw.setdefault("ylabel", "frequency (kHz)")
            kw.setdefault("ylim", (0.0, top * 1e-3))
            return plot.spectrum_map(self.particles, self.f * 1e-3, P.T, ax=ax, **kw)
        if mode == "mean":
            ax = plot.notebook_axes(ax)
            kw.setdefault("xlim", (0.0, top * 1e-3))
            kw.setdefault("label", f"mean of particles {_int_range(self.particles)}")
            return plot.spectrum_line(self.f * 1e-3, _nanmean0(P), ax=ax, xlabel="frequency (kHz)", **kw)
        raise ValueError(f"mode={mode!r}; use 'map' or 'mean'")


class WavenumberMap(MapResult):
    """Result of :func:`wavenumber_map`: unpacks as ``t, k, P`` (as it always did).

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
    k : ndarray, shape (n_k,), rad/particle
    P : ndarray, shape (n_k, n_t) or (n_rep, n_k, n_t)
    mode : {"mixed", "heavy", "light"}
        The sub-lattice the spectrum was taken of.
    particles : ndarray of int
        The particles used.
    repetitions : {"mean", "all"}
    scaling : {"density", "spectrum"}
    onesided : bool
    """

    _fields = ("t", "k", "P")
    _extra = ("mode", "particles", "repetitions", "scaling", "onesided")

    def _mean_power(self):
        P = np.asarray(self.P, dtype=float)
        return _nanmean0(P) if P.ndim == 3 else P

    def __repr__(self):
        return (f"WavenumberMap({self.mode}, {_shape(self.P)} {self.scaling} ({self.repetitions} over repetitions), "
                f"particles {_int_range(self.particles)}, k 0..{self.k[-1] / np.pi:.3g} pi rad/particle, "
                f"t {_finite_range(self.t, 1e3, '.3g', 'ms')})")

    def plot(self, ax=None, *, mode="map", t_window=None, **kw):
        """Draw the spectrum; returns the Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`).
        mode : {"map", "mean"}
            ``"map"``: wavenumber versus time, 0 to pi (the paper's Fig. 3d-f and supplement Figs. 5-6);
            ``"mean"``: the power averaged over the frames in ``t_window``, as a line, with its peaks
            readable against pi/2 (the aliasing reading of :func:`true_wavenumbers`).
        t_window : (float, float), s, optional
            Frames averaged for ``"mean"`` (default all).
        **kw
            Passed to the plot function.
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        P = self._mean_power()
        if mode == "map":
            ax = plot.notebook_axes(ax)
            kw.setdefault("xlabel", "time (ms)")
            kw.setdefault("ylabel", "wavenumber (rad/particle)")
            kw.setdefault("yticks_pi", True)
            kw.setdefault("ylim", (0.0, min(np.pi, float(self.k[-1]))))
            kw.setdefault("dynamic_range_db", 40.0)
            kw.setdefault("title", f"wavenumber spectrum ({self.mode})")
            return plot.spectrum_map(self.t * 1e3, self.k, P, ax=ax, **kw)
        if mode == "mean":
            cols = np.ones(self.t.size, dtype=bool) if t_window is None else \
                (self.t >= t_window[0]) & (self.t <= t_window[1])
            if not cols.any():
                raise ValueError(f"t_window={t_window!r} s holds no frame (t {self.t[0]:.3g}..{self.t[-1]:.3g} s)")
            ax = plot.notebook_axes(ax)
            kw.setdefault("xlim", (0.0, min(np.pi, float(self.k[-1]))))
            kw.setdefault("xticks_pi", True)
            kw.setdefault("label", f"{self.mode}, mean over {int(cols.sum())} frames")
            return plot.spectrum_line(self.k, np.nanmean(P[:, cols], axis=1), ax=ax,
                                      xlabel="wavenumber (rad/particle)", **kw)
        raise ValueError(f"mode={mode!r}; use 'map' or 'mean'")


def frequency_map(surface_map, *, window="hann", nfft=None, scaling="density", detrend=False,
                  t_window=None, repetitions="mean"):
    """Frequency spectrum of every particle's velocity: the paper's particle-vs-frequency map.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
    window, nfft, scaling, detrend
        As in :func:`frequency_spectrum`.
    t_window : (float, float), optional, s
        Restrict to this time range first (inclusive).
    repetitions : {"mean", "all"}
        ``"mean"``: average the repetitions' power spectra (missing traces skipped; NaN where a
        particle has none); ``"all"``: one spectrum per repetition.

    Returns
    -------
    FrequencyMap
        Unpacks as ``f, P``: ``f`` (n_f,) in Hz; ``P`` (n_p, n_f), or (n_rep, n_p, n_f) for ``"all"``, in
        (m/s)^2/Hz for ``"density"`` and (m/s)^2 for ``"spectrum"``, its rows following
        ``surface_map.particles``. It also keeps ``particles`` and plots itself (:meth:`FrequencyMap.plot`).

    Notes
    -----
    Memory (``"mean"``): blocks of particles of about :data:`~ldvkit._blocks.BLOCK_VALUES`
    values each, so beyond the map and the output ``(n_p, n_f)`` the temporaries are a few tens of MB;
    ``"all"`` transforms the whole map at once (its output is the map's size).

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> t = np.arange(4000) * 1e-6
    >>> v = np.sin(2 * np.pi * 8e3 * t)[None, None, :] * np.ones((2, 3, 1))
    >>> m = SurfaceMap(t, [1, 2, 3], v, [0, 1, 2], [1, 1, 1], [True] * 3, 1.0, 1.0)
    >>> f, P = frequency_map(m)
    >>> P.shape, float(f[np.argmax(P[0])])
    ((3, 2001), 8000.0)
    """
    want_all = _want_all(repetitions)
    m = surface_map if t_window is None else surface_map.select(t_window=t_window)
    ctx = dict(particles=np.asarray(m.particles).copy(), repetitions=repetitions, scaling=scaling,
               t_span_s=float(m.t[-1] - m.t[0]) if m.n_t > 1 else 0.0)
    if want_all:
        return FrequencyMap(*frequency_spectrum(m.v, m.sample_rate, window=window, nfft=nfft, scaling=scaling, axis=-1,
                                                detrend=detrend), **ctx)
    # the mean over repetitions, a block of particles at a time: the FFT's temporaries then stay near
    # BLOCK_VALUES values each instead of the whole map's (issue 9, scale); every particle is independent
    per = block_length(m.n_rep * max(m.n_t, int(nfft or 0)))
    f, out = None, None
    for j in range(0, m.n_p, per):
        f, P = frequency_spectrum(m.v[:, j:j + per], m.sample_rate, window=window, nfft=nfft, scaling=scaling, axis=-1,
                                  detrend=detrend)
        if out is None:
            out = np.empty((m.n_p, P.shape[-1]), dtype=P.dtype)
        out[j:j + per] = _nanmean0(P)
    return FrequencyMap(f, out, **ctx)


def _nanmean0(P):
    """Mean over repetitions (axis 0) of the traces present (:func:`ldvkit._stats.nan_stats`)."""
    return nan_stats(P, axis=0)[0].astype(P.dtype, copy=False)


# ---------------------------------------------------------------------------------- wavenumber
def _sublattice(x, mode, heavy, axis):
    """Take the mixed profile, or the heavy / light sub-lattice, along ``axis``; returns (y, spacing)."""
    x = np.moveaxis(np.asarray(x), axis, -1)
    n = x.shape[-1]
    if heavy is None:
        heavy = np.zeros(n, dtype=bool)
        heavy[0::2] = True
    heavy = np.asarray(heavy, dtype=bool)
    if heavy.shape != (n,):
        raise AnalysisError(f"heavy has shape {heavy.shape}; need ({n},), one flag per particle along axis {axis}")
    if mode == "mixed":
        return x, 1.0
    # the two sub-lattices are the particle parities; with a diatomic chain the heavy flags
    # must alternate (homogeneous chain: odd particles count as the "heavy" sub-lattice)
    if heavy.all() or not heavy.any():
        first = 0
    else:
        first = int(np.flatnonzero(heavy)[0]) % 2
        expect = np.zeros(n, dtype=bool)
        expect[first::2] = True
        if not np.array_equal(heavy, expect):
            bad = int(np.flatnonzero(heavy != expect)[0])
            raise AnalysisError(f"heavy/light flags do not alternate (first mismatch at position {bad}); "
                                "the sub-lattice modes need an alternating chain of consecutive particles")
    start = first if mode == "heavy" else 1 - first
    y = x[..., start::2]
    if y.shape[-1] < 2:
        raise AnalysisError(f"the {mode} sub-lattice has {y.shape[-1]} particle(s); need at least 2")
    return y, 2.0


def wavenumber_spectrum(profile, *, mode="mixed", heavy=None, window="hann", nfft=None,
                        scaling="density", detrend=False, axis=-1, return_onesided=False):
    """Wavenumber spectrum of a velocity profile along the chain.

    Parameters
    ----------
    profile : array_like, m/s
        Velocities of consecutive particles along ``axis`` (e.g. a map's particles at one time).
    mode : {"mixed", "heavy", "light"}
        ``"mixed"``: all particles, lattice constant one particle; ``"heavy"`` / ``"light"``: one
        sub-lattice (every second particle), lattice constant two particles.
    heavy : array_like of bool, optional
        Heavy flag per particle along ``axis``; default alternating, heavy first (DESIGN.md).
        A homogeneous chain (all True) splits into odd ("heavy") and even ("light") particles.
    window, nfft, scaling, detrend
        As in :func:`frequency_spectrum`; ``nfft`` counts samples of the profile actually
        transformed (the sub-lattice for ``"heavy"``/``"light"``).
    axis : int
        Particle axis.
    return_onesided : bool
        False (default, as the paper's supplement figures): ``k`` spans ``[0, 2 pi / a)`` with the
        mirror image, so the mixed spectrum is symmetric about ``pi`` and a sub-lattice's about
        ``pi/2``. True: ``[0, pi / a]`` only, folded power (scipy's one-sided convention).

    Returns
    -------
    k : ndarray, rad/particle
        Wavenumbers (lattice constant ``a`` = 1 particle mixed, 2 particles for a sub-lattice).
        Multiply by ``1 / d_avg`` (average heavy/light diameter, m) for rad/m.
    P : ndarray
        ``"density"``: (m/s)^2 per (rad/particle); ``"spectrum"``: (m/s)^2. ``axis`` replaced by k.

    Raises
    ------
    ValueError
        Unknown mode or scaling, heavy flags that do not alternate, a sub-lattice below 2 particles.

    Notes
    -----
    Paper, supplement III: a sub-lattice samples the chain every two particles, so its spectrum
    cannot tell ``k`` from ``pi - k`` (spatial aliasing); :func:`true_wavenumbers` combines the
    two sub-lattices.

    Examples
    --------
    Two alternating profiles at wavenumber pi/2 (supplement Fig. 5):

    >>> import numpy as np
    >>> n = np.arange(200)
    >>> x = np.where(n % 2 == 0, 0.3, 1.0) * np.cos(np.pi / 2 * n)
    >>> k, P = wavenumber_spectrum(x, mode="heavy")
    >>> round(float(k[np.argmax(P)] / np.pi), 3)
    0.5
    """
    _check_mode(mode)
    y, a = _sublattice(profile, mode, heavy, axis)
    f, P = _periodogram(y, 1.0 / a, window, nfft, detrend, scaling, -1, return_onesided)
    k = 2.0 * np.pi * f
    if not return_onesided:
        k = np.mod(k, 2.0 * np.pi / a)      # scipy returns [0, fs/2) then negative: map to [0, 2 pi/a)
        order = np.argsort(k, kind="stable")
        k = k[order]
        P = P[..., order]
    if scaling == "density":
        P = P / (2.0 * np.pi)                 # per cycle/particle -> per rad/particle
    return k, np.moveaxis(P, -1, axis)


def _map_profiles(surface_map, particles):
    """(n_rep, n_p, n_t) velocities of consecutive particles, gaps filled from the repetition mean."""
    m = surface_map if particles is None else surface_map.select(particles=particles)
    if m.n_p > 1 and np.any(np.diff(m.particles) != 1):
        gap = int(np.flatnonzero(np.diff(m.particles) != 1)[0])
        raise AnalysisError(f"wavenumber spectra need consecutive particles; the map jumps from particle "
                            f"{m.particles[gap]} to {m.particles[gap + 1]} (pass particles=(first, last))")
    none = m.count() == 0
    if none.any():
        raise AnalysisError(f"particles {m.particles[none].tolist()} have no trace in any repetition; choose a "
                            f"range without them with particles=(first, last)")
    return m


def _profiles_at(m, cols):
    """``m.v[:, :, cols]`` (a copy), a missing value filled from the mean over the repetitions that have it."""
    x = m.v[:, :, cols]
    if np.isnan(x).any():
        x = np.where(np.isnan(x), nan_stats(x, axis=0)[0][None], x)
    return x


def wavenumber_map(surface_map, *, mode="mixed", window="hann", nfft=None, scaling="density",
                   detrend=False, particles=None, return_onesided=False, repetitions="mean", frame_step=1):
    """Wavenumber spectrum along the chain at every time: the paper's wavenumber-vs-time map.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
        Consecutive particles (select a range with ``particles``). A trace missing in one
        repetition is filled from the mean of the others; a particle missing in all is an error.
    mode, window, nfft, scaling, detrend, return_onesided
        As in :func:`wavenumber_spectrum`.
    particles : (int, int), optional
        First and last particle number to use.
    repetitions : {"mean", "all"}
        Average the repetitions' power, or keep one map per repetition.
    frame_step : int
        Take every ``frame_step``-th time frame (each frame's spectrum is computed as with 1; a figure
        of a long record needs no more frames than it has pixels).

    Returns
    -------
    WavenumberMap
        Unpacks as ``t, k, P``: ``t`` (n_t,) in s, the map's times (every ``frame_step``-th); ``k`` (n_k,) in
        rad/particle; ``P`` (n_k, n_t), or (n_rep, n_k, n_t) for ``"all"``, the power per wavenumber and time
        (time last, DESIGN.md; units as in :func:`wavenumber_spectrum`). It also keeps ``mode`` and
        ``particles`` and plots itself (:meth:`WavenumberMap.plot`).

    Notes
    -----
    Memory (``"mean"``): blocks of frames of about :data:`~ldvkit._blocks.BLOCK_VALUES` values
    each (a missing trace filled block by block), so beyond the map and the output the temporaries are
    a few tens of MB; ``"all"`` transforms every frame at once.

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> n = np.arange(100); t = np.arange(5) * 1e-6
    >>> v = np.cos(0.48 * np.pi * n)[:, None] * np.ones(5)
    >>> m = SurfaceMap(t, n + 1, v, n * 0.0175, np.ones(100), n % 2 == 0, 1.0, 1.0)
    >>> t_, k, P = wavenumber_map(m, return_onesided=True)
    >>> P.shape, round(float(k[np.argmax(P[:, 0])] / np.pi), 2)
    ((51, 5), 0.48)
    """
    want_all = _want_all(repetitions)
    if isinstance(frame_step, bool) or not isinstance(frame_step, (int, np.integer)) or frame_step < 1:
        raise ValueError(f"frame_step={frame_step!r}; need an integer >= 1")
    m = _map_profiles(surface_map, particles)
    frames = np.arange(0, m.n_t, int(frame_step))

    def spectrum(cols):
        return wavenumber_spectrum(_profiles_at(m, cols), mode=mode, heavy=m.heavy, window=window, nfft=nfft,
                                   scaling=scaling, detrend=detrend, axis=1, return_onesided=return_onesided)
    ctx = dict(mode=mode, particles=np.asarray(m.particles).copy(), repetitions=repetitions, scaling=scaling,
               onesided=bool(return_onesided))
    if want_all:
        k, P = spectrum(frames)
        return WavenumberMap(m.t[frames].copy(), k, P, **ctx)
    # the mean over repetitions, a block of frames at a time (every frame is independent): the complex
    # temporaries (two values each) stay near BLOCK_VALUES values instead of n_rep x nfft x n_t (issue 9, scale)
    per = block_length(2 * m.n_rep * max(int(nfft or 0), m.n_p))
    k, out = None, None
    for j in range(0, frames.size, per):
        k, P = spectrum(frames[j:j + per])
        if out is None:
            out = np.empty((P.shape[1], frames.size), dtype=P.dtype)
        out[:, j:j + per] = _nanmean0(P)
    return WavenumberMap(m.t[frames].copy(), k, out, **ctx)


# ------------------------------------------------------------------------------ aliasing reading
@dataclass
class WavenumberReading:
    """Result of :func:`true_wavenumbers` (wavenumbers in rad/particle).

    Attributes
    ----------
    k_heavy, k_light : ndarray, rad/particle
        Dominant wavenumber of each sub-lattice, folded into ``[0, pi/2]`` (a sub-lattice cannot
        tell ``k`` from ``pi - k``).
    peaks : ndarray, shape (..., 4), rad/particle
        The wavenumbers in ``[0, pi]`` these imply, ``{k_h, pi - k_h, k_l, pi - k_l}``, sorted, with
        coincident ones (within ``tol``) given once and the rest NaN: one peak at ``pi/2`` when
        both sub-lattices oscillate at ``pi/2``, the mirrored pair when they share another
        wavenumber, four peaks when they differ.
    n_peaks : ndarray of int
        Number of distinct peaks (1, 2, 3 or 4).
    mixed_power : ndarray, shape (..., 4)
        The mixed spectrum (power, as ``scaling``) at each peak; NaN where ``peaks`` is NaN.
    """

    k_heavy: np.ndarray
    k_light: np.ndarray
    peaks: np.ndarray
    n_peaks: np.ndarray
    mixed_power: np.ndarray

    def __repr__(self):
        def pi(a):
            return _finite_range(np.asarray(a, dtype=float) / np.pi, 1.0, ".3g") + " pi"
        return (f"WavenumberReading({_shape(self.k_heavy)}: k_heavy {pi(self.k_heavy)}, k_light {pi(self.k_light)}, "
                f"{_finite_range(self.n_peaks, 1.0, '.0f')} distinct peak(s) in [0, pi], rad/particle)")


def _dominant(k, P, band, nyquist_bin):
    """Interpolated peak wavenumber of a one-sided spectrum P (last axis, bins 0..Nyquist) in ``band``.

    Parabolic interpolation on the log power, the spectrum mirrored about 0 and the Nyquist
    wavenumber (where a real signal's spectrum is symmetric), so a peak at pi/2 stays there.
    scipy's one-sided periodogram does not double the 0 and Nyquist bins; they are doubled
    here so every bin compares like with like.
    """
    P = P.copy()
    P[..., 0] *= 2
    if nyquist_bin:
        P[..., -1] *= 2
    sel = (k >= band[0]) & (k <= band[1])
    if not sel.any():
        raise AnalysisError(f"band {band} rad/particle holds no wavenumber bin")
    cand = np.where(sel, np.where(np.isnan(P), -np.inf, P), -np.inf)
    i = np.argmax(cand, axis=-1)
    dk = k[1] - k[0]
    lp = np.log(np.maximum(np.nan_to_num(P, nan=0.0), np.finfo(float).tiny))
    pad = np.concatenate([lp[..., 1:2], lp, lp[..., -2:-1]], axis=-1)   # mirror at both ends
    y0 = np.take_along_axis(pad, i[..., None], -1)[..., 0]
    y1 = np.take_along_axis(pad, (i + 1)[..., None], -1)[..., 0]
    y2 = np.take_along_axis(pad, (i + 2)[..., None], -1)[..., 0]
    off = parabolic_vertex(y0, y1, y2)[0]
    kk = np.clip(k[i] + off * dk, k[0], k[-1])
    return np.where(np.all(np.isnan(P), axis=-1), np.nan, kk)


def true_wavenumbers(profile, *, heavy=None, window="hann", nfft=None, band=(0.0, np.pi / 2),
                     tol=None, axis=-1):
    """Aliasing-aware reading of a diatomic profile: combine the heavy and light sub-lattice spectra.

    Parameters
    ----------
    profile : array_like, m/s
        Velocities of consecutive particles along ``axis`` (heavy first unless ``heavy`` says).
    heavy : array_like of bool, optional
        As in :func:`wavenumber_spectrum`.
    window, nfft
        As in :func:`wavenumber_spectrum`; default ``nfft`` zero-pads each sub-lattice to
        16 times its length (rounded to a power of two) for peak positions finer than a bin.
    band : (float, float), rad/particle
        Search range for each sub-lattice's dominant peak within ``[0, pi/2]`` (e.g.
        ``(0.3, pi/2)`` to skip the low-wavenumber leading pulse and read the tail).
    tol : float, rad/particle, optional
        Two peaks closer than this count as one; default half the sub-lattice's bin width
        ``pi / n_sub`` (the resolution of the data, not of the zero padding).
    axis : int
        Particle axis.

    Returns
    -------
    WavenumberReading

    Notes
    -----
    Paper, supplement III. Each sub-lattice (lattice constant two particles) has a spectrum on
    ``[0, pi)`` symmetric about ``pi/2``; its peak ``k`` in ``[0, pi/2]`` stands for ``k`` or
    ``pi - k``. The mixed signal shows, in ``[0, pi]``, both of each sub-lattice's pair on top
    of each other. So both sub-lattices at ``pi/2`` give one peak, both at ``k != pi/2`` the pair
    ``k, pi - k``, different wavenumbers four peaks.

    Examples
    --------
    >>> import numpy as np
    >>> n = np.arange(400)
    >>> x = np.where(n % 2 == 0, 0.4 * np.cos(0.48 * np.pi * n), np.cos(0.48 * np.pi * n + 1.0))
    >>> r = true_wavenumbers(x)
    >>> int(r.n_peaks), np.round(r.peaks[:2] / np.pi, 2).tolist()
    (2, [0.48, 0.52])
    """
    x = np.moveaxis(np.asarray(profile), axis, -1)
    n = x.shape[-1]
    n_sub = n // 2
    if n_sub < 4:
        raise AnalysisError(f"true_wavenumbers needs at least 8 particles; got {n}")
    lo, hi = float(band[0]), float(band[1])
    if not (0.0 <= lo < hi <= np.pi / 2 + 1e-12):
        raise ValueError(f"band={band!r}; need 0 <= low < high <= pi/2 rad/particle")
    if nfft is None:
        nfft = int(2 ** np.ceil(np.log2(16 * n_sub)))
    if tol is None:
        tol = 0.5 * np.pi / n_sub
    kw = dict(heavy=heavy, window=window, nfft=nfft, scaling="spectrum", axis=-1, return_onesided=True)
    kh, Ph = wavenumber_spectrum(x, mode="heavy", **kw)
    kl, Pl = wavenumber_spectrum(x, mode="light", **kw)
    k_h = _dominant(kh, Ph, (lo, hi), nfft % 2 == 0)
    k_l = _dominant(kl, Pl, (lo, hi), nfft % 2 == 0)
    cand = np.stack([k_h, np.pi - k_h, k_l, np.pi - k_l], axis=-1)
    cand = np.sort(cand, axis=-1)
    peaks = cand.copy()
    for j in range(1, 4):
        prev = peaks[..., :j]
        dup = np.any(np.abs(cand[..., j:j + 1] - prev) <= tol, axis=-1)
        peaks[..., j] = np.where(dup, np.nan, cand[..., j])
    peaks = np.sort(peaks, axis=-1)                 # NaN (duplicates) last
    n_peaks = np.sum(np.isfinite(peaks), axis=-1)
    km, Pm = wavenumber_spectrum(x, mode="mixed", heavy=heavy, window=window, nfft=2 * nfft,
                                 scaling="spectrum", axis=-1, return_onesided=True)
    idx = np.clip(np.searchsorted(km, np.nan_to_num(peaks, nan=0.0)), 0, km.size - 1)
    mp = np.take_along_axis(Pm, idx.reshape(Pm.shape[:-1] + (4,)), -1)
    mp = np.where(np.isnan(peaks), np.nan, mp)
    return WavenumberReading(k_h, k_l, peaks, n_peaks, mp)
