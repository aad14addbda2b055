"""Waves and their speed: velocity traces, repetitions of one particle, the paper's insets, pulse speed."""
from __future__ import annotations

import numpy as np

from ._axes import MEASURED, SIM_HEAVY, SIM_LIGHT, _ax, _ms, _integer_axis, _window_limits

__all__ = ["traces", "repetition_overlay", "repetition_residuals", "heavy_light_triplet",
           "pulse_speed_profile", "speed_force"]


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
