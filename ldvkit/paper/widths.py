"""Solitary-wave widths (Fig. S8): the long-wavelength formula, simulated dimers and synthetic experiments.

Each task is a picklable top-level function returning plain numbers, for a process pool or a dask worker.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

import sim

from .. import analysis, synth
from ..surface import SurfaceMap
from ._common import HEAVY_RADIUS_M, quiet
from .config import SCAN_DT_S, SCAN_METHOD
from .measured import folder_map

__all__ = ["dimer_dispersion_factor", "analytic_width", "width_run", "synth_width"]


def dimer_dispersion_factor(e):
    """D(e) = 4 (1 - e + e^2) / (1 + e)^2: the dimer's long-wavelength dispersion over the homogeneous chain's.

    Expanding the acoustic branch of a linear dimer (masses M, eM, one spring constant, spacing a)
    gives ``w^2 = c^2 k^2 [1 - (k a)^2 (1 - e + e^2) / (3 (1 + e)^2)]``; the homogeneous chain has
    ``1/12`` in place of the fraction, so the ratio is D (1 at e = 1, 4 as e -> 0).
    """
    e = np.asarray(e, dtype=float)
    return 4.0 * (1.0 - e + e * e) / (1.0 + e) ** 2


def analytic_width(e):
    """Long-wavelength width of the dimer's solitary wave, particles: 4.97 sqrt(D(e)).

    Nesterenko's compacton ``cos^4`` has support ``5 pi / sqrt(10) = 4.967`` particles in the
    homogeneous chain; the width scales with the square root of the dispersion coefficient,
    hence ``4.97 sqrt(D)``: 4.97 at e = 1, 9.93 as e -> 0.
    """
    return 5.0 * math.pi / math.sqrt(10.0) * np.sqrt(dimer_dispersion_factor(e))


def width_run(mass_ratio, label, s):
    """Simulated solitary-wave width (n + 1 rule at 0.1 % of the peak) of a dimer chain of this mass ratio."""
    with quiet():
        ch = sim.diatomic_chain(s.width_beads, HEAVY_RADIUS_M, mass_ratio=float(mass_ratio))
        # time for the pulse to reach the last counted particle: ~ 25 us per particle at 0.94 m/s, with margin
        t_end = 32e-6 * (s.width_particles[1] + 15)
        res = sim.simulate(ch, t_end=t_end, dt=SCAN_DT_S, method=SCAN_METHOD)
        m = SurfaceMap.from_result(res)
        w = analysis.solitary_wave_width(m, threshold=1e-3, particles=tuple(s.width_particles))
        return {"label": label, "mass_ratio": float(mass_ratio), "width": float(w.wavelength_particles),
                "std": float(w.std), "n_frames": int(w.n_frames)}


def synth_width(mass_ratio, label, s, seed):
    """Width from a synthetic experiment (``ldvkit synth`` folder) of a dimer chain, through the report pipeline.

    The folder is written to a temporary directory, run through the report's stages
    (:func:`ldvkit.paper.measured.folder_map`) and removed afterwards.  Returns the width
    (mean over frames, as ``summary.json``'s ``wavelength_particles``), the scatter as the
    standard deviation over repetitions of each repetition's mean width, and the frame std.
    """
    with quiet():
        ch = sim.diatomic_chain(s.synth_beads, HEAVY_RADIUS_M, mass_ratio=float(mass_ratio))
        with tempfile.TemporaryDirectory(prefix="ldvkit-paper-") as tmp:
            folder = synth.make_folder(ch, Path(tmp) / label, repetitions=s.synth_repetitions, seed=seed)
            _, smap, n_rej = folder_map(folder)
        w = analysis.solitary_wave_width(smap, particles=tuple(s.synth_particles))
        per_rep = np.array([np.nanmean(r) if np.isfinite(r).any() else np.nan for r in w.widths])
        per_rep = per_rep[np.isfinite(per_rep)]
        return {"label": label, "mass_ratio": float(mass_ratio), "width": float(w.wavelength_particles),
                "std_frames": float(w.std), "std_repetitions": float(np.std(per_rep, ddof=1)) if per_rep.size > 1
                else float("nan"), "per_repetition": per_rep, "n_frames": int(w.n_frames), "n_rejected": n_rej}
