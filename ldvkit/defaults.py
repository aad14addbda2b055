"""Defaults of an experiment description, written once (a leaf module: it imports nothing).

``experiment.toml``'s parser (:mod:`ldvkit.experiment`), the command line (:mod:`ldvkit.commands`)
and the synthetic experiment (:class:`ldvkit.synth.SynthConfig`) read these; README and DESIGN.md
document them. The simulator :mod:`sim` never imports ldvkit, so ``sim.Striker``'s default velocity
is its own constant; ``tests/test_import_contracts.py`` checks that it equals :data:`V0_M_S`.
"""
from __future__ import annotations

__all__ = ["V0_M_S", "V0_STD_M_S", "ANGLE_DEG", "SCALE_M_S_PER_V", "LDV_CHANNEL", "TRIGGER_CHANNEL",
           "TRIGGER_POLARITY", "MATERIAL", "WALL", "DELAY_S", "DPI"]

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
