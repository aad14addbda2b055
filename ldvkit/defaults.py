"""Defaults of an experiment description, written once (a leaf module: it imports nothing).

``experiment.toml``'s parser (:mod:`ldvkit.experiment`), the command line (:mod:`ldvkit.commands`)
and the synthetic experiment (:class:`ldvkit.synth.SynthConfig`) read these; README and DESIGN.md
document them. The simulator :mod:`sim` never imports ldvkit, so ``sim.Striker``'s default velocity
is its own constant; ``tests/test_import_contracts.py`` checks that it equals :data:`V0_M_S`.
"""
from __future__ import annotations

__all__ = ["V0_M_S", "V0_STD_M_S", "ANGLE_DEG", "SCALE_M_S_PER_V", "LDV_CHANNEL", "TRIGGER_CHANNEL",
           "TRIGGER_POLARITY", "MATERIAL", "WALL", "DELAY_S", "DPI", "CHECKS", "N_BEADS", "DT_S", "METHOD",
           "SWEEP_SAMPLE_RATE_HZ", "PAPER_SAMPLE_RATE_HZ", "SWEEP_ENERGY_AT", "ENERGY_N_PARTICLES",
           "ENERGY_N_PARTICLES_R1", "SWEEP_DPI", "PAPER_DPI"]

#: Nominal striker (impact) velocity, m/s (the paper's 0.94 +- 0.017 m/s).
V0_M_S = 0.94
#: Shot-to-shot scatter of the striker velocity (one standard deviation), m/s.
V0_STD_M_S = 0.017
#: LDV beam angle to the chain axis, degrees (velocity = measured / cos(angle)).
ANGLE_DEG = 45.0
#: Decoder sensitivity, (m/s)/V.
SCALE_M_S_PER_V = 0.125
#: The LDV channel's name, as the file's reader gives it.
LDV_CHANNEL = "CH1"
#: The trigger (piezo sensor bead) channel's name.
TRIGGER_CHANNEL = "CH2"
#: +1 when compression gives a positive trigger voltage.
TRIGGER_POLARITY = 1
#: Bead material, a key of :data:`sim.MATERIALS`.
MATERIAL = "chrome_steel"
#: A rigid wall after the last bead.
WALL = True
#: Decoder group delay removed before alignment, s.
DELAY_S = 0.0
#: Resolution of the report's PNG figures, dots per inch (7 in wide -> ~900 px).
DPI = 130

#: Beads of the numerical chains of ``ldvkit sweep`` and the paper's Figs. 2-4.
N_BEADS = 300
#: Integration step of the sweep's and the paper's simulations, s.
DT_S = 1e-7
#: Their integrator (``sim.simulate(method=...)``): classical fourth-order Runge-Kutta.
METHOD = "rk4"
#: Sample rate of the sweep's simulated velocities, Hz (enough for the parabolic peak refinement).
SWEEP_SAMPLE_RATE_HZ = 250e3
#: Sample rate of the paper's numerical chains, Hz.
PAPER_SAMPLE_RATE_HZ = 500e3
#: Particles (1-based) at which the sweep measures the leading-pulse energy.
SWEEP_ENERGY_AT = (40, 80)
#: Particles in the leading-pulse energy (the count centred on particle P), any chain but R1.
ENERGY_N_PARTICLES = 7
#: The same count for a first-resonance (R1) chain: its beating packet is wider.
ENERGY_N_PARTICLES_R1 = 9
#: Resolution of ``sweep.png``, dots per inch.
SWEEP_DPI = 110
#: Resolution of the paper's figures, dots per inch.
PAPER_DPI = 110

#: Thresholds of the report's physics checks (:mod:`ldvkit.report.checks`); each can be set in
#: experiment.toml ``[checks]`` under the same name.
CHECKS = {
    # energy_exceeds_input: E/E0 above 1 + max(energy_excess, 3 standard errors of the mean)
    "energy_excess": 0.1,
    # first_bead_velocity: measured / simulated leading peak of the first measured bead outside this range
    "first_bead_ratio_min": 0.75,
    "first_bead_ratio_max": 1.33,
    # speed_vs_model: measured / simulated pulse speed off by more than this fraction
    "speed_tolerance": 0.15,
    # speed_vs_model without a simulation: measured / Nesterenko speed outside this range (diatomic
    # chains are slower than the homogeneous chain of heavy beads the law describes)
    "speed_law_ratio_min": 0.5,
    "speed_law_ratio_max": 1.5,
    # v0_implausible: a stated v0 more than this factor from the nominal or from what its trigger implies
    "v0_factor": 2.0,
    # most_rejected: fewer ok shots than this fraction is an error (the CLI's --min-ok)
    "min_ok": 0.5,
    # particle_offset: the arrival times fit a shift of whole beads this much better than none
    "offset_improvement": 0.5,
}
