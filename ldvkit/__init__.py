"""ldvkit: laser Doppler vibrometer experiments on granular crystals.

Read shots (native CSV and instrument exports), find each impact, align and stitch
particle-by-time surface maps, analyse spectra, pulse energy and speed, and compare with
the bundled Hertzian chain simulator :mod:`sim`.

Build a report from a folder with :func:`ldvkit.build_report` (``ldvkit.report`` is the package that
does it; calling ``ldvkit.report(folder, out)`` still works, deprecated).

Heavy sub-modules are imported on first use (the module ``__getattr__`` below), so ``import ldvkit``
and the CLI start fast: the simulator's numba, matplotlib and h5py load only when needed.
"""
from __future__ import annotations

import importlib

from ._version import __version__

from .experiment import Experiment, read_experiment
from .shot import Shot, ShotMeta, ShotSet
from .surface import SurfaceMap

# name -> (module, attribute or None for the module itself)
_LAZY = {
    "read_shot": ("ldvkit.io", "read_shot"),
    "read_folder": ("ldvkit.io", "read_folder"),
    "write_shot": ("ldvkit.io", "write_shot"),
    "io": ("ldvkit.io", None),
    "synth": ("ldvkit.synth", None),
    "align": ("ldvkit.align", None),
    "stitch": ("ldvkit.stitch", None),
    "analysis": ("ldvkit.analysis", None),
    "plot": ("ldvkit.plot", None),
    "report": ("ldvkit.report", None),
    "build_report": ("ldvkit.report.build", "build_report"),
    "check_folder": ("ldvkit.report.build", "check_folder"),
}

__all__ = ["__version__", "Experiment", "read_experiment", "Shot", "ShotMeta", "ShotSet", "SurfaceMap", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        mod_name, attr = _LAZY[name]
        mod = importlib.import_module(mod_name)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ldvkit' has no attribute {name!r}")

