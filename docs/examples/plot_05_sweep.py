"""
A parameter sweep
=================

:func:`ldvkit.sweep.run` simulates every point of a grid and measures each (leading-pulse energy at chosen
particles, pulse speed, solitary-wave width, ...). ``ldvkit sweep NAME=VALUES ... -o OUT`` does the same from the
command line and writes ``sweep.csv``, ``sweep.json``, ``runs.h5`` and ``sweep.png`` (each metric against each
swept parameter, drawn here with the same function).
"""
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from ldvkit import sweep
from ldvkit.sweep.outputs import write_figure

df = sweep.run({"mass_ratio": [0.3, 0.45, 0.59, 0.8, 1.0]}, n_beads=50, energy_at=[10, 40], jobs=1)
print(df[["mass_ratio", "E_lead_p10", "E_lead_p40", "speed_m_s", "width_particles", "status"]])

# %%
# How much of the leading pulse's energy is left at particle 40, against the mass ratio (the paper's resonances
# keep more of it).
fig, ax = plt.subplots(figsize=(5, 3), layout="constrained")
ax.plot(df["mass_ratio"], df["E_lead_p40"] / df["E_lead_p10"], "o-")
ax.set_xlabel("mass ratio m/M")
ax.set_ylabel(r"$E_{40} / E_{10}$")

# %%
# ``sweep.png``, as ``ldvkit sweep`` writes it.
png = write_figure(Path(tempfile.mkdtemp()) / "sweep.png", df)
img = plt.imread(png)
fig, ax = plt.subplots(figsize=(4, 6), layout="constrained")
ax.imshow(img)
ax.set_axis_off()
