"""
Leading-pulse energy with error bars
====================================

The energy carried by the leading pulse (kinetic plus the contacts' potential energy of the particles around it),
normalized by the impact energy E0 = 1/2 M0 v0^2, with its spread over repetitions. The simulation of the user's
own chain (``experiment.simulate``, striker included) is drawn beside it.
"""
from pathlib import Path

import ldvkit
from ldvkit import analysis

ROOT = Path(ldvkit.__file__).resolve().parents[1]
shots = ldvkit.read_folder(ROOT / "sample_data" / "R1")
smap = ldvkit.stitch.stitch(ldvkit.align.process(shots, jobs=1))

# %%
# 9 particles for a first-resonance chain like R1 (7 otherwise), the paper's rule; it reads the experiment's chain
# as well as the map.
n = analysis.pulse_energy_particles(shots.experiment)
energy = analysis.leading_pulse_energy(smap, n_particles=n)
print(energy)

# %%
# The same chain and striker, simulated over the map's time span.
model = shots.experiment.simulate(t_end=float(smap.t[-1]), as_map=True)
sim_energy = analysis.leading_pulse_energy(model, n_particles=n)
ax = energy.plot(sim=sim_energy)
ax.set_title(f"R1: leading-pulse energy over {n} particles")

# %%
# Pulse speed along the chain, measured and simulated.
speed = analysis.pulse_speed(smap)
print(speed)
speed.plot(sim=analysis.pulse_speed(model))
