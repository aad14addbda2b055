"""
Spectra and the aliasing reading
================================

A diatomic chain's frequency spectrum per particle, and its wavenumber spectrum along the chain at every time,
for the whole chain (``mixed``) and for each sub-lattice (``heavy``, ``light``). A sub-lattice samples the chain
every second particle, so it cannot tell a wavenumber ``k`` from ``pi - k`` (spatial aliasing, the paper's
supplement III); :func:`ldvkit.analysis.true_wavenumbers` combines the two sub-lattices to read the true ones.
"""
import matplotlib.pyplot as plt
import numpy as np

import sim
from ldvkit import SurfaceMap, analysis

# a 60-bead R1 chain (light/heavy mass ratio 0.59), 1.5 ms after the impact
res = sim.simulate(sim.paper_chain("R1", n_beads=60), t_end=1.5e-3)
smap = SurfaceMap.from_result(res)

# %%
# Frequency spectrum of every particle (``f, P = analysis.frequency_map(smap)`` unpacks as before).
fr = analysis.frequency_map(smap)
print(fr)
fr.plot(dynamic_range_db=50)

# %%
# Wavenumber spectra over time: the mixed signal and the two sub-lattices.
fig, axes = plt.subplots(1, 3, figsize=(11, 3), layout="constrained")
for ax, mode in zip(axes, analysis.MODES):
    wk = analysis.wavenumber_map(smap, mode=mode, nfft=256)
    wk.plot(ax=ax, colorbar=mode == "light")
print(wk)

# %%
# The aliasing reading
# --------------------
# Two alternating profiles at 0.48 pi rad/particle (heavy amplitude 0.3, light 1.0): each sub-lattice sees its peak
# at 0.48 pi or at pi - 0.48 pi = 0.52 pi, and cannot tell which. The mixed spectrum holds both peaks;
# ``true_wavenumbers`` names them.
n = np.arange(200)
profile = np.where(n % 2 == 0, 0.3, 1.0) * np.cos(0.48 * np.pi * n + 0.7)
reading = analysis.true_wavenumbers(profile)
print(reading)
print("peaks (units of pi):", np.round(reading.peaks[np.isfinite(reading.peaks)] / np.pi, 3))
fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
for mode in analysis.MODES:
    k, P = analysis.wavenumber_spectrum(profile, mode=mode, nfft=1024)
    keep = k <= np.pi
    ax.plot(k[keep] / np.pi, 10 * np.log10(P[keep] / P.max() + 1e-12), label=mode)
for kp in reading.peaks[np.isfinite(reading.peaks)]:
    ax.axvline(kp / np.pi, color="k", ls=":", lw=0.8)
ax.set_ylim(-60, 3)
ax.set_xlim(0.35, 0.65)
ax.set_xlabel(r"wavenumber ($\pi$ rad/particle)")
ax.set_ylabel("power (dB re max)")
ax.legend()
