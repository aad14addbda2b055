"""Paper-style matplotlib figures: surface maps, spectra maps, pulse energy, traces, inventory.

Every function draws on a given :class:`matplotlib.axes.Axes` (or makes a figure when
``ax`` is None) and returns the Axes, so figures compose into multi-panel layouts.  Figures
are built with :class:`matplotlib.figure.Figure` directly (no pyplot state, Agg canvas), so
they are safe in worker processes and never open windows.  Axes carry units; colour maps
carry colour bars; time is shown in ms.

Use :func:`paper_style` around figure construction for print-size fonts, and
:func:`figure_png` to render a figure to PNG bytes.

The package is split by figure family; every public name is importable from ``ldvkit.plot``:

- ``_axes``: the print style, pyplot-free figures, the colours, the shared axis helpers;
- ``_maps``: surface maps (block-wise statistics of a map, binned to an image);
- ``_spectra``: spectrum maps and lines, anti-resonance widths;
- ``_energy``: the leading-pulse energy;
- ``_waves``: traces, repetitions, the heavy/light insets, the pulse speed;
- ``_shots``: impact offsets, striker velocities and the inventory of an experiment's shots.

``import ldvkit.plot`` loads matplotlib but not :mod:`matplotlib.pyplot` (only :func:`notebook_axes` does).

Examples
--------
A simulated R1 chain's surface map, as in the paper's Fig. 2:

>>> import sim
>>> from ldvkit import SurfaceMap, plot
>>> m = SurfaceMap.from_result(sim.simulate(sim.paper_chain("R1"), t_end=1.5e-3))   # doctest: +SKIP
>>> with plot.paper_style():                                                       # doctest: +SKIP
...     fig = plot.new_figure(4.8, 3.0)
...     plot.surface_map(m, ax=fig.add_subplot())
...     png = plot.figure_png(fig)
>>> png[:4]                                                                        # doctest: +SKIP
b'\x89PNG'
"""
from __future__ import annotations

from .._deprecation import module_getattr
from .. import _blocks
from ._axes import MEASURED, PAPER_STYLE, SIM_HEAVY, SIM_LIGHT, figure_png, new_figure, notebook_axes, paper_style
from ._energy import energy
from ._maps import MAX_IMAGE_COLUMNS, surface_image, surface_map, surface_percentile
from ._shots import STATUS_CODES, impact_offsets, inventory, striker_velocities
from ._spectra import power_top, spectrum_line, spectrum_map, width_histogram
from ._waves import (heavy_light_triplet, pulse_speed_profile, repetition_overlay, repetition_residuals, speed_force,
                     traces)

__all__ = ["PAPER_STYLE", "paper_style", "new_figure", "figure_png", "surface_map", "spectrum_map",
           "energy", "traces", "repetition_overlay", "repetition_residuals", "impact_offsets", "striker_velocities",
           "inventory", "pulse_speed_profile", "heavy_light_triplet", "STATUS_CODES", "notebook_axes", "power_top",
           "spectrum_line", "width_histogram", "speed_force"]

# plot.BLOCK_ELEMENTS was plot.py's own copy of the block size; the one block size is _blocks'
__getattr__ = module_getattr(__name__, {"BLOCK_ELEMENTS": ("ldvkit._blocks.BLOCK_VALUES",
                                                           lambda: _blocks.BLOCK_VALUES)})
