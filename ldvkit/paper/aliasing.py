"""The supplement's two aliasing demonstrations (Figs. S5, S6): two profiles mixed in an alternating way.

A "heavy" profile ``A_h cos(k n)`` on the even positions and a "light" one ``A_l cos(k n + phi)``
on the odd positions (``n`` = particle index): each sub-lattice (lattice constant two particles)
has a spectrum on ``[0, pi)`` symmetric about ``pi/2``, and the mixed signal shows in ``[0, pi]``
the peaks of both on top of each other: one peak at ``pi/2`` when ``k = pi/2`` (Fig. S5), the
pair ``k, pi - k`` otherwise (Fig. S6, ``k = 0.48 pi``).  Computed with the public
:func:`ldvkit.analysis.wavenumber_spectrum`.
"""
from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from ..analysis import wavenumber_spectrum

__all__ = ["demonstration", "spectral_peaks"]


def spectral_peaks(k, P, *, lo=0.0, hi=np.pi, rel_height=0.1):
    """Wavenumbers of the local maxima of ``P`` in ``[lo, hi]`` above ``rel_height`` of its maximum there.

    Parameters
    ----------
    k : ndarray, rad/particle
    P : ndarray, same shape
    lo, hi : float, rad/particle
    rel_height : float

    Returns
    -------
    ndarray, rad/particle, ascending
    """
    k = np.asarray(k, dtype=float)
    P = np.asarray(P, dtype=float)
    sel = (k >= lo - 1e-12) & (k <= hi + 1e-12)
    kk, PP = k[sel], P[sel]
    if PP.size == 0 or not np.any(PP > 0):
        return np.zeros(0)
    # pad so a maximum on the band edge (e.g. at pi/2 for a sub-lattice) counts
    pad = np.concatenate([[0.0], PP, [0.0]])
    idx, _ = find_peaks(pad, height=rel_height * PP.max())
    return kk[idx - 1]


def demonstration(k_over_pi, *, n_particles=200, heavy_amplitude=0.3, light_amplitude=1.0, phase=0.7,
                  oversample=16):
    """One demonstration: the two profiles, their sub-lattice spectra and the mixed spectrum.

    Parameters
    ----------
    k_over_pi : float
        The common wavenumber of both profiles, in units of pi rad/particle (0.5 or 0.48).
    n_particles : int
        Length of the mixed profile.
    heavy_amplitude, light_amplitude : float, m/s
        The heavy beads oscillate less than the light ones (supplement III).
    phase : float, rad
        Phase of the light profile against the heavy one.
    oversample : int
        Zero padding of the FFTs (spectra on a finer wavenumber grid).

    Returns
    -------
    dict
        ``n``, ``x_fine``/``heavy_fine``/``light_fine`` (the continuous curves), ``mixed`` (the
        alternating profile); ``k_heavy``/``P_heavy``, ``k_light``/``P_light`` (two-sided, 0..pi),
        ``k_mixed``/``P_mixed`` (0..2 pi); ``peaks_heavy``, ``peaks_light``, ``peaks_mixed``
        (rad/particle, in [0, pi]).
    """
    k = float(k_over_pi) * np.pi
    n = np.arange(int(n_particles))
    heavy = n % 2 == 0
    h = heavy_amplitude * np.cos(k * n)
    lt = light_amplitude * np.cos(k * n + phase)
    mixed = np.where(heavy, h, lt)
    nfft_sub = oversample * n.size // 2
    kw = dict(heavy=heavy, window="boxcar", scaling="spectrum")
    kh, Ph = wavenumber_spectrum(mixed, mode="heavy", nfft=nfft_sub, **kw)
    kl, Pl = wavenumber_spectrum(mixed, mode="light", nfft=nfft_sub, **kw)
    km, Pm = wavenumber_spectrum(mixed, mode="mixed", nfft=oversample * n.size, **kw)
    x_fine = np.linspace(0, min(40, n.size - 1), 800)
    return {"k": k, "n": n, "heavy": heavy, "mixed": mixed,
            "x_fine": x_fine, "heavy_fine": heavy_amplitude * np.cos(k * x_fine),
            "light_fine": light_amplitude * np.cos(k * x_fine + phase),
            "k_heavy": kh, "P_heavy": Ph, "k_light": kl, "P_light": Pl, "k_mixed": km, "P_mixed": Pm,
            "peaks_heavy": spectral_peaks(kh, Ph, hi=np.pi),
            "peaks_light": spectral_peaks(kl, Pl, hi=np.pi),
            "peaks_mixed": spectral_peaks(km, Pm, hi=np.pi)}
