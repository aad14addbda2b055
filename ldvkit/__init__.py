"""ldvkit: laser Doppler vibrometer experiments on granular crystals.

Read shots (native CSV and instrument exports), find each impact, align and stitch
particle-by-time surface maps, analyse spectra, pulse energy and speed, and compare with
the bundled Hertzian chain simulator :mod:`sim`.

Build a report from a folder with :func:`ldvkit.build_report` (``ldvkit.report`` is the package that
does it; calling ``ldvkit.report(folder, out)`` still works, deprecated).

Every public name (sub-packages included) loads on first use, through ``lazy_loader`` reading the stub
``__init__.pyi`` (as scikit-image and MNE-Python do; the stub is also what type checkers and IDEs read), so
``import ldvkit`` and the CLI start fast: numpy, the simulator's numba, matplotlib and h5py load only when needed.
"""
from __future__ import annotations

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
