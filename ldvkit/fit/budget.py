"""The energy budget: how much of the leading pulse's loss is redistribution and how much dissipation.

For a folder at its nominal v0 (experiment.toml), with the fitted elastic parameters: ``lossless`` is the
leading-pulse energy / E0 of the simulation without dissipation, ``fitted`` that of the fitted law, both at
the moment each particle's leading peak passes (:func:`ldvkit.analysis.leading_pulse_energy`: the first
time its tracked window centre reaches the particle); ``redistribution = 1 - lossless``,
``dissipation = lossless - fitted``; ``measured`` the same energy of the measured traces of the v0 group
nearest the nominal (mean, std over repetitions, n).
"""
from __future__ import annotations

import numpy as np

from .. import analysis
from ..analysis import AnalysisError
from ..surface import SurfaceMap
from . import laws as _laws

__all__ = ["window_half", "energy_at_peaks", "model_energies", "measured_energies"]

_BUDGET_RATE_HZ = 2e6


def window_half(smap) -> int:
    """Half the number of particles the leading-pulse energy sums (3 for 7, 4 for the R1 chain's 9)."""
    return analysis.pulse_energy_particles(smap) // 2


def energy_at_peaks(smap, particles):
    """Leading-pulse energy / E0 of each repetition of ``smap`` when its leading peak reaches each particle.

    Returns
    -------
    ndarray, shape (n_rep, len(particles))
        NaN where the peak never reaches the particle, or the window lacks data.
    """
    curve = analysis.leading_pulse_energy(smap, n_particles=analysis.pulse_energy_particles(smap))
    out = np.full((smap.n_rep, len(particles)), np.nan)
    for r in range(smap.n_rep):
        c = curve.centre[r]
        for j, n in enumerate(particles):
            hit = np.nonzero(np.isfinite(c) & (c >= n))[0]
            if hit.size:
                out[r, j] = curve.curves[r, hit[0]]
    return out


def model_energies(problem, fi, st, particles):
    """(lossless, fitted) energies at the peaks of ``particles`` for folder ``fi`` at state ``st``."""
    f = problem.folders[fi]
    chain = problem.chain(fi, st)
    out = []
    for lossless in (True, False):
        res = _laws.simulate(chain, f["striker_radius_m"], f["v_nominal"], f["t_end"] * 1.3,
                             law=None if lossless else problem.law, coeffs={} if lossless else st["coeffs"],
                             drag_rate=None if lossless else st["drag"], sample_rate=_BUDGET_RATE_HZ)
        out.append(energy_at_peaks(SurfaceMap.from_result(res), particles)[0])
    return out[0], out[1], res


def measured_energies(fd, particles):
    """Measured energies at the peaks (n_rep, n) for folder data ``fd`` (the group nearest the nominal v0),
    or None with the reason."""
    g_near = int(np.argmin([abs(g["v0_m_s"] - fd.v0_nominal) for g in fd.groups]))
    smap = fd.smap
    keep = np.zeros(smap.v.shape[:2], bool)
    v0 = smap.striker_velocity_m_s
    for tr in fd.traces:
        if tr["group"] == g_near:
            keep[tr["rep"], tr["ip"]] = True
    # every trace of the group (fitted or not: the last beads' short windows still count here)
    near = np.isfinite(v0) & (np.abs(v0 - fd.groups[g_near]["v0_m_s"]) < 0.1 * fd.groups[g_near]["v0_m_s"])
    keep |= near & ~smap.missing
    v = np.where(keep[..., None], smap.v, np.nan)
    m = SurfaceMap(smap.t, smap.particles, v, smap.positions_m, smap.masses_kg, smap.heavy, smap.striker_velocity_m_s,
                   smap.v0_nominal, smap.striker_mass_kg, smap.bead_beta, smap.stitching, smap.repetitions, smap.chain,
                   dict(smap.provenance))
    try:
        return energy_at_peaks(m, particles), None
    except AnalysisError as e:
        return None, str(e)
