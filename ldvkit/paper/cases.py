"""The paper's four numerical chains (Figs. 2-4) and the striker scan's map (Fig. S7 b): one task each.

Each task is a picklable top-level function returning plain numpy arrays and numbers (small: what the
figures and claims need), so it can run in a process pool or on a dask worker.
"""
from __future__ import annotations

import math

import numpy as np

import sim
from sim.chain import light_radius

from .. import analysis
from ..defaults import V0_M_S
from ..surface import SurfaceMap
from ._common import HEAVY_RADIUS_M, first_time, quiet

__all__ = ["energy_by_particle", "case_run", "striker_map"]


def energy_by_particle(curve, centre, n_p):
    """Leading-pulse energy per particle: the mean of ``curve`` over the times its window is centred there.

    Parameters
    ----------
    curve, centre : ndarray, shape (n_t,)
        E/E0 and the window centre (particle number) of one repetition
        (:class:`ldvkit.analysis.EnergyCurve` ``curves[r]``, ``centre[r]``).
    n_p : int
        Particles of the map.

    Returns
    -------
    particle : ndarray of int, shape (n,)
        Particle numbers the window was centred on at least once.
    energy : ndarray, shape (n,)
        Mean E/E0 while centred there.
    """
    c = np.asarray(centre, dtype=float)
    e = np.asarray(curve, dtype=float)
    ok = np.isfinite(c) & np.isfinite(e)
    idx = c[ok].astype(int)
    s = np.bincount(idx, weights=e[ok], minlength=n_p + 1)
    n = np.bincount(idx, minlength=n_p + 1)
    p = np.flatnonzero(n > 0)
    return p, s[p] / n[p]


# ------------------------------------------------------------------------------- the four chains
def case_run(case, s):
    """The numerical chain of one paper case (Figs. 2-4): energy, maps, spectra, tail readings.

    Parameters
    ----------
    case : {"AR1", "R1", "AR2", "R2"}
    s : PaperSettings

    Returns
    -------
    dict
        ``energy`` (window, t_s, mean, centre, particle, E_particle), ``surface`` (t_s, particles,
        v: decimated to <= 1200 times), ``inset`` (a zoom at full time resolution), ``freq``
        (f_hz <= 25 kHz, P per particle), ``wavenumber`` (t_s, k, P, one-sided, mixed, whole
        chain, decimated), ``speed_m_s``, ``energy_error``, ``tail`` (peak frequency and
        wavenumber readings used by the claims).
    """
    with quiet():
        res = sim.simulate(sim.paper_chain(case, s.n_beads), t_end=s.t_end_s, dt=s.dt_s, method=s.method,
                           sample_rate=s.sample_rate_hz)
        m = SurfaceMap.from_result(res)
        window = analysis.pulse_energy_particles(res.chain)            # 9 for R1, else 7
        ec = analysis.leading_pulse_energy(m, n_particles=window)
        p, Ep = energy_by_particle(ec.curves[0], ec.centre[0], m.n_p)
        out = {"case": case, "mass_ratio": float(res.chain.masses[1] / res.chain.masses[0]),
               "energy_error": float(res.energy_error()),
               "energy": {"window": window, "t_s": m.t[::10].copy(), "mean": ec.mean[::10].copy(),
                          "centre": ec.centre[0, ::10].copy(), "particle": p, "E_particle": Ep}}
        n_show = min(s.shown_particles, m.n_p)
        t_show = first_time(ec.centre[0], m.t, n_show - 4)
        t_show = min(m.t[-1], 1.1 * t_show) if np.isfinite(t_show) else m.t[-1]
        keep = m.t <= t_show
        step = max(1, int(math.ceil(keep.sum() / 1200)))
        vv = m.v[0, :n_show][:, keep]
        out["surface"] = {"t_s": m.t[keep][::step].copy(), "particles": m.particles[:n_show].copy(),
                          "v": vv[:, ::step].astype(np.float32)}
        # insets: AR2's train, R1's beating packet after ~80 particles, R2's tail behind the pulse
        out["inset"] = _inset(m, ec.centre[0], case)
        # frequency spectra per particle (Fig. 3 a-c)
        # over the time before the leading pulse reaches the wall (the reflection would mix in)
        t_wall = first_time(ec.centre[0], m.t, m.n_p - window // 2 - 2)
        t_wall = m.t[-1] if not np.isfinite(t_wall) else t_wall
        f, P = analysis.frequency_map(m.select(particles=(1, n_show)), t_window=(0.0, t_wall))
        fk = f <= 25e3
        out["freq"] = {"f_hz": f[fk].copy(), "P": P[:, fk].astype(np.float32), "particles": m.particles[:n_show].copy()}
        band = (f >= 3e3) & (f <= 30e3)
        rows = (m.particles[:n_show] >= 20) & (m.particles[:n_show] <= 80)
        mean_tail = np.mean(P[rows][:, band], axis=0)
        f_tail = float(f[band][np.argmax(mean_tail)])
        # wavenumber spectra over time (Fig. 3 d-f), mixed heavy and light particles, whole chain
        step_k = max(1, int(math.ceil(m.n_t / 1500)))
        tk = m.t[::step_k]
        k, Pk = analysis.wavenumber_spectrum(m.v[0][:, ::step_k], mode="mixed", heavy=m.heavy, axis=0,
                                             return_onesided=True, nfft=4 * m.n_p)
        out["wavenumber"] = {"t_s": tk.copy(), "k": k.copy(), "P": Pk.astype(np.float32), "t_wall_s": float(t_wall)}
        # the tail's wavenumber: time-averaged mixed spectrum while the pulse runs from particle 40 to the wall
        t40 = first_time(ec.centre[0], m.t, 40)
        tw = (tk >= (t40 if np.isfinite(t40) else 0.0)) & (tk <= t_wall)
        Pavg = np.mean(Pk[:, tw], axis=1) if tw.any() else np.full(k.size, np.nan)
        out["tail"] = {"f_peak_hz": f_tail, "f_band_hz": [3e3, 30e3], "f_particles": [20, 80],
                       "f_mean_spectrum": mean_tail.astype(np.float32), "f_hz": f[band].copy(),
                       "k": k.copy(), "P_k_avg": Pavg, "t_avg_s": [float(t40), float(t_wall)]}
        # leading-pulse speed: the report's (half-maximum arrivals, README "Which pulse speed"), particles
        # 20..min(280, n - 20)
        try:
            out["speed_m_s"] = float(analysis.pulse_speed(m, particles=(20, min(280, m.n_p - 20))).pulse_speed_m_s)
        except analysis.AnalysisError:
            out["speed_m_s"] = float("nan")
        return out


def _inset(m, centre, case):
    """A zoom of the map: AR2's train (particles 40..100), R1's beating packet (70..130), R2's tail.

    R2's zoom ends when the leading pulse reaches particle ``p1`` (140, or the chain's end) and
    spans the 130 particles behind it: the regular tail (I) just behind the pulse, the irregular
    one (II) further back.  Time decimated to <= 800 samples.
    """
    n = m.n_p
    if case == "R2":
        p1 = min(140, n - 6)
        p0 = max(1, p1 - 130)
        t1 = first_time(centre, m.t, p1)
        t1 = m.t[-1] if not np.isfinite(t1) else t1
        t0 = max(0.0, t1 - 1.6e-3)
    else:
        p0, p1 = {"R1": (70, 130)}.get(case, (40, 100))
        p1 = min(p1, n)
        p0 = min(p0, p1 - 10)
        t0 = first_time(centre, m.t, p0)
        t1 = first_time(centre, m.t, p1 - 2)
        t0 = 0.0 if not np.isfinite(t0) else max(0.0, t0 - 0.8e-3)
        t1 = m.t[-1] if not np.isfinite(t1) else min(m.t[-1], t1 + 0.1e-3)
    sel = (m.t >= t0) & (m.t <= t1)
    step = max(1, int(math.ceil(sel.sum() / 800)))
    return {"t_s": m.t[sel][::step].copy(), "particles": m.particles[p0 - 1:p1].copy(),
            "v": m.v[0, p0 - 1:p1][:, sel][:, ::step].astype(np.float32), "lead_particle": int(p1)}


def striker_map(ratio, s):
    """Surface map (particles 1..100, decimated) of AR2 struck by a striker of mass ratio ``ratio`` (Fig. S7 b)."""
    ch = sim.paper_chain("AR2", s.striker_beads)
    rs = light_radius(HEAVY_RADIUS_M, ratio)
    t_end = min(s.striker_t_end_s, 4e-3)
    res = sim.simulate(ch, t_end=t_end, striker=sim.Striker(V0_M_S, radius=rs), dt=s.dt_s, method=s.method)
    m = SurfaceMap.from_result(res, particles=np.arange(1, min(100, ch.n_beads) + 1))
    step = max(1, int(math.ceil(m.n_t / 1000)))
    return {"t_s": m.t[::step].copy(), "particles": m.particles.copy(), "v": m.v[0][:, ::step].astype(np.float32),
            "striker_mass_ratio": float(ratio)}
