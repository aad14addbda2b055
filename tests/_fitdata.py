"""Synthetic 'measured' maps with a known dissipative law, for the fit's truth-recovery tests.

Each repetition is one impact at its own v0 (all its particles measured in that impact), simulated with the
true law on a 1 MHz grid starting 100 us before the impact, plus white noise of ``noise`` x v0 (the synth
default 0.3 % of the peak velocity). Cheaper than a shot folder (no trigger, ADC, alignment), so the fit's
statistics are tested on their own; tests/test_fit.py also runs the whole pipeline on a synth folder.
"""
from __future__ import annotations

import numpy as np

import sim
from ldvkit.experiment import parse_experiment
from ldvkit.fit import data as fdata
from ldvkit.stitch import chain_arrays
from ldvkit.surface import SurfaceMap


def experiment(case="AR1", n_beads=16, v0=0.94):
    light = {"AR1": 19.05, "R1": 15.978}[case]
    return parse_experiment(f"""
[chain]
material = "chrome_steel"
heavy_diameter_mm = 19.05
light_diameter_mm = {light}
n_beads = {n_beads}
wall = true
[striker]
diameter_mm = 19.05
velocity_m_s = {v0}
[ldv]
angle_deg = 45
scale_m_s_per_V = 0.125
channel = "ldv"
[trigger]
channel = "trigger"
""")


def truth_map(exp, dissipation, v0s, *, t_end=None, noise=0.003, seed=0):
    """(SurfaceMap, chain): one repetition per entry of ``v0s``, every particle, noisy."""
    rng = np.random.default_rng(seed)
    chain = exp.chain.to_sim()
    n = chain.n_beads
    t_end = t_end if t_end is not None else 30e-6 * n + 150e-6
    t = np.arange(-100, int(t_end * 1e6) + 1) * 1e-6
    v = np.zeros((len(v0s), n, t.size))
    for r, v0 in enumerate(v0s):
        res = sim.simulate(chain, t[-1], sim.Striker(velocity=float(v0), radius=exp.striker.radius_m),
                           sample_rate=1e6, dissipation=dissipation)
        v[r, :, 100:] = res.v[:, : t.size - 100]
        v[r] += noise * v0 * rng.standard_normal((n, t.size))
    particles = np.arange(1, n + 1)
    pos, mass, heavy, bb = chain_arrays(exp, particles)
    v0arr = np.repeat(np.asarray(v0s, dtype=float)[:, None], n, axis=1)
    smap = SurfaceMap(t, particles, v, pos, mass, heavy, v0arr, exp.striker.velocity_m_s,
                      exp.striker_mass_kg, bb, "raw", np.arange(1, len(v0s) + 1), chain)
    return smap, chain


def fit_data(exp, dissipation, v0s, *, label="truth", **kw):
    smap, chain = truth_map(exp, dissipation, v0s, **kw)
    return fdata.combine([fdata.from_map(smap, exp, label, chain=chain)])
