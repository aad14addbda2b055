"""
Align and stitch a folder of shots
==================================

A shot folder holds ``experiment.toml`` (the chain, striker, LDV and trigger), an optional manifest ``shots.csv``
and one file per shot. :func:`ldvkit.align.process` finds each shot's impact moment from the sensor-bead trigger
(a fit of the Hertzian onset), converts the LDV signal to particle velocity and checks every shot;
:func:`ldvkit.stitch.stitch` builds the particle-by-time map, Hertz-rescaled to the nominal impact velocity.
"""
from pathlib import Path

import matplotlib.pyplot as plt

import ldvkit
from ldvkit import align, stitch

ROOT = Path(ldvkit.__file__).resolve().parents[1]
shots = ldvkit.read_folder(ROOT / "sample_data" / "R1")
print(shots)

# %%
# Each input shot gets a record (ok, or rejected with a reason); in Jupyter ``processed`` shows them as a table.
processed = align.process(shots, jobs=1)
print(processed)
print(processed.records[0].to_json())

# %%
# The stitched map prints in one line; ``smap.plot()`` draws particle versus time (the paper's Fig. 2).
smap = stitch.stitch(processed)
print(smap)
smap.plot(t_max=1.2e-3, title="R1: mean over repetitions")

# %%
# The spread over repetitions, the same way (``statistic="std"``), and one particle's repetitions.
fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3), layout="constrained")
smap.plot(ax=a, statistic="std", t_max=1.2e-3, title="s.d. over repetitions")
ldvkit.plot.repetition_overlay(smap, 12, ax=b, t_window=(0.1e-3, 0.6e-3))
