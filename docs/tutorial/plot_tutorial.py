"""
From scope files to the paper's figures
=======================================

The whole way in one script: a folder of oscilloscope exports and its ``experiment.toml``, the report
(``ldvkit report FOLDER -o OUT`` from the command line), then the map, the spectra and the energy as the paper
draws them.

The folder here is written by ldvkit's synthetic experiment (``ldvkit synth``), as Tektronix 4/5/6-series CSV
exports: the R1 chain (34 beads, light/heavy mass ratio 0.59), particles 1 to 24, three repetitions each. A lab's
folder looks the same: the scope's files, a manifest ``shots.csv`` saying which particle and repetition each file
is, and ``experiment.toml``.
"""
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import ldvkit
from ldvkit import align, analysis, plot, stitch, synth

work = Path(tempfile.mkdtemp())
folder = synth.make_folder("R1", work / "R1_scope", repetitions=3, particles=range(1, 25), format="tektronix",
                           seed=7)
print(sorted(p.name for p in folder.iterdir())[:6], "...")
print((folder / "shots.csv").read_text().splitlines()[:3])

# %%
# ``experiment.toml`` describes the chain, the striker, the LDV (angle, decoder scale, channel) and the trigger.
# The channels are named as the scope's files name them.
text = (folder / "experiment.toml").read_text()
print(text[:text.index("[synth]")])

# %%
# The report
# ----------
# ``ldvkit report FOLDER -o OUT`` (here from Python: :func:`ldvkit.build_report`) writes ``report.html`` (one page,
# figures embedded), ``summary.json``, ``stitched.h5`` and ``figures/``. The summary is also returned.
summary = ldvkit.build_report(folder, work / "report", jobs=1)
print(f"{summary['n_shots']} shots read, {len(summary['bad_shots'])} rejected; stitching {summary['stitching']}")
print(f"pulse speed {summary['pulse_speed_m_s']:.1f} m/s, width {summary['wavelength_particles']:.2f} particles")
print(sorted(p.name for p in (work / "report" / "figures").iterdir()))

# %%
# The same steps in Python
# ------------------------
shots = ldvkit.read_folder(folder)
processed = align.process(shots, jobs=1)
smap = stitch.stitch(processed)
print(smap)
model = shots.experiment.simulate(t_end=float(smap.t[-1]), as_map=True)      # the chain and striker of the toml

# %%
# Fig. 2: the surface map, particle versus time, beside the simulation.
with plot.paper_style():
    fig, (a, b) = plt.subplots(1, 2, figsize=(7.0, 2.8), layout="constrained", sharex=True, sharey=True)
    smap.plot(ax=a, t_max=1.2e-3, title="measured (mean of 3)", colorbar=False)
    model.select(particles=(1, 24)).plot(ax=b, t_max=1.2e-3, title="simulation")

# %%
# Fig. 3: the frequency spectrum of every particle and the wavenumber spectrum of the heavy sub-lattice over time.
with plot.paper_style():
    fig, (a, b) = plt.subplots(1, 2, figsize=(7.0, 2.8), layout="constrained")
    analysis.frequency_map(smap).plot(ax=a, dynamic_range_db=40, title="frequency spectrum per particle")
    analysis.wavenumber_map(smap, mode="heavy", nfft=64).plot(ax=b, title="heavy sub-lattice")

# %%
# Fig. 4: the leading-pulse energy with error bars over repetitions, and the model's.
n = analysis.pulse_energy_particles(smap)
energy = analysis.leading_pulse_energy(smap, n_particles=n)
print(energy)
with plot.paper_style():
    ax = energy.plot(sim=analysis.leading_pulse_energy(model.select(particles=(1, 24)), n_particles=n))
    ax.figure.set_size_inches(4.5, 3.0)

# %%
# The map for other tools: ``stitched.h5`` opens in xarray with its coordinates (``pip install "ldvkit[xarray]"``),
# and ``smap.to_xarray()`` gives the same Dataset in memory.
import xarray as xr  # noqa: E402

with xr.open_dataset(work / "report" / "stitched.h5", engine="h5netcdf", group="map") as ds:
    print(ds["v"])
    print("largest |mean| velocity at particle 12:",
          float(np.abs(ds["v"].sel(particle=12).mean("repetition")).max()), ds["v"].attrs["units"])

# %%
# Every figure of the paper, its numbers checked against the paper's claims, comes from one command (minutes):
#
# .. code-block:: bash
#
#    ldvkit paper -o paper_out          # claims.json, figures/*.png, data.h5, paper.html
#    ldvkit paper -o paper_out --quick  # shorter chains, for a first look
