"""``ldvkit fit``: how much a chain dissipates, by fitting dissipative contact laws to measured shots.

=============  ===========================================================================================
data           :mod:`~ldvkit.fit.data`: read, align, raw-stitch; each trace's v0, noise, leading-pulse window
laws           :mod:`~ldvkit.fit.laws`: the laws' coefficients and the one adapter to the simulator
model          :mod:`~ldvkit.fit.model`: parameters (the Hertz degeneracy refused), shared-v0 simulations,
               weighted residuals
engine         :mod:`~ldvkit.fit.engine`: ``scipy.optimize.least_squares``, Jacobian columns and bootstrap
               replicates as tasks on the sweep executors
budget         :mod:`~ldvkit.fit.budget`: redistribution vs dissipation of the leading-pulse energy
run, page      :func:`fit_folders` (fit.json, fit.h5, fit.html written atomically), the HTML page
=============  ===========================================================================================
"""
from .data import FitData, load
from .laws import LAW_NAMES, available_laws
from .model import FREE_NAMES, V0_GRID_REL, DegenerateError, build_problem
from .run import fit_folders

__all__ = ["fit_folders", "load", "FitData", "build_problem", "DegenerateError", "LAW_NAMES", "FREE_NAMES",
           "V0_GRID_REL", "available_laws"]
