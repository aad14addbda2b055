"""The measured part of the reproduction: a shot folder through the report's own stages, beside the simulation.

:func:`folder_map` is :func:`ldvkit.report.build.check_folder` (read, align by the Hertz onset, stitch
rescaled, the report's quantities and checks), so the paper's measured energies are the report's.
"""
from __future__ import annotations

import numpy as np

import sim

from .. import analysis
from ..report.build import check_folder
from ..surface import SurfaceMap
from ._common import quiet

__all__ = ["folder_map", "measured_run"]


def folder_map(folder):
    """A shot folder through the report's stages: ``(FolderAnalysis, stitched map, number of rejected shots)``.

    Raises
    ------
    ValueError, OSError
        As :func:`ldvkit.report.build.check_folder` (no shot read, none usable, no such folder).
    """
    fa = check_folder(folder, rescale=True, method="hertz")
    n_rej = sum(1 for r in fa.processed.records if r["status"] == "rejected")
    return fa, fa.smap, n_rej


def measured_run(folder, case):
    """Measured (shot folder) vs numerical leading-pulse energy and traces on the experimental chain.

    Parameters
    ----------
    folder : path
        A shot folder of one of the paper's chains.
    case : str
        Its case (a label: the energy window is the report's, 9 particles for R1, else 7).

    Returns
    -------
    dict
        ``energy`` (t_s, mean, std, n), ``sim_energy`` (t_s, E), ``map`` (t_s, particles, mean v),
        ``triplet`` (first particle, measured mean/std and numerical traces of three particles),
        ``n_shots``, ``n_rejected``, ``chain`` text.
    """
    with quiet():
        fa, smap, n_rej = folder_map(folder)
        ex = fa.shotset.experiment
        ec = fa.meas.energy                       # the report's measured leading-pulse energy of this folder
        window = analysis.pulse_energy_particles(smap)      # the report's rule: 9 for R1, else 7
        chain = ex.chain.to_sim()
        res = sim.simulate(chain, t_end=max(float(smap.t[-1]), 1e-4) + 1e-5,
                           striker=sim.Striker(ex.striker.velocity_m_s, radius=ex.striker.radius_m))
        sm = SurfaceMap.from_result(res)
        es = analysis.leading_pulse_energy(sm, n_particles=window)
        # a heavy-light-heavy triplet in the middle of the chain
        n = int(smap.particles[-1])
        first = max(1, n // 2 - 1)
        if first % 2 == 0:
            first += 1
        trip = {"first": first, "t_s": smap.t.copy(), "sim_t_s": sm.t.copy()}
        mean, std = smap.mean(), smap.std(ddof=1)
        for k in range(3):
            p = first + k
            i = int(np.flatnonzero(smap.particles == p)[0])
            trip[f"measured_{k}"] = mean[i].copy()
            trip[f"measured_std_{k}"] = std[i].copy()
            trip[f"sim_{k}"] = sm.v[0, p - 1].copy()
            trip[f"heavy_{k}"] = bool(smap.heavy[i])
        return {"case": case, "window": window, "n_shots": len(fa.shotset.shots), "n_rejected": n_rej,
                "n_rep": int(smap.n_rep),
                "energy": {k: np.array(ec[k], copy=True) for k in ("t_s", "mean", "std", "n")},
                "sim_energy": {"t_s": es.t_s.copy(), "E": es.mean.copy()},
                "map": {"t_s": smap.t.copy(), "particles": smap.particles.copy(), "v": mean.astype(np.float32)},
                "triplet": trip, "folder": str(folder)}
