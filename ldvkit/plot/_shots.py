"""The shots of an experiment: impact times, striker velocities and the particle x repetition inventory."""
from __future__ import annotations

import matplotlib as mpl
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from .._deprecation import renamed_parameter
from ._axes import SIM_HEAVY, _ax, _edges, _integer_axis

__all__ = ["STATUS_CODES", "impact_offsets", "striker_velocities", "inventory"]


#: Codes of :func:`inventory`'s status grid.
STATUS_CODES = {"missing": 0, "ok": 1, "rejected": 2}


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


@renamed_parameter(nominal="v0_nominal")
def striker_velocities(particle, velocity_m_s, ok, ax=None, *, v0_nominal=None):
    """Striker velocity of each shot versus particle, with the nominal value ``v0_nominal`` (m/s) as a line
    (``nominal`` is its deprecated name)."""
    ax = _ax(ax)
    p = np.asarray(particle, dtype=float)
    v = np.asarray(velocity_m_s, dtype=float)
    ok = np.asarray(ok, dtype=bool)
    ax.plot(p[ok], v[ok], "o", ms=3.5, color=SIM_HEAVY, label="ok shots")
    bad = ~ok & np.isfinite(v)
    if bad.any():
        ax.plot(p[bad], v[bad], "x", color="k", label="rejected")
    if v0_nominal is not None:
        ax.axhline(v0_nominal, color="0.4", ls=":", lw=0.8, label=f"nominal {v0_nominal:.3g} m/s")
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
