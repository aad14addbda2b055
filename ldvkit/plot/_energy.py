"""The leading-pulse energy over time, measured and simulated."""
from __future__ import annotations

import numpy as np

from ._axes import MEASURED, SIM_HEAVY, _ax, _ms

__all__ = ["energy"]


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
