"""Folder of shots -> HTML report, summary.json, figures and stitched HDF5.

The one public entry point is :func:`ldvkit.build_report` (defined in :mod:`ldvkit.report.build`)::

    summary = ldvkit.build_report("sample_data/R1", "out/R1")

Modules: :mod:`~ldvkit.report.build` (sequences read -> align -> stitch -> analyse -> write),
:mod:`~ldvkit.report.quantities` (the analysis the report runs, and its notes),
:mod:`~ldvkit.report.tasks` (figure contents and captions), :mod:`~ldvkit.report.figures` (rendering),
:mod:`~ldvkit.report.summary` (the summary.json contract), :mod:`~ldvkit.report.page` (the page, built with
:class:`ldvkit._html.Page`), :mod:`~ldvkit.report.outdir` (safe output folder; the atomic swap is
:mod:`ldvkit._files`'). The escaped-HTML page, the atomic folder swap and the JSON writer sit below the report
(``ldvkit fit`` and the paper use them too).

``ldvkit.report`` is this package. Calling it, ``ldvkit.report(folder, out)``, is the deprecated
spelling of ``ldvkit.build_report(folder, out)`` and still works (with a DeprecationWarning); it no
longer hides the package, so ``import ldvkit.report.build`` works.
"""
from __future__ import annotations

import sys
import types

from .._deprecation import warn_deprecated


class _CallablePackage(types.ModuleType):
    """The package, callable for the old ``ldvkit.report(folder, out, ...)`` spelling."""

    def __call__(self, folder, out, **options):
        warn_deprecated("ldvkit.report(folder, out)", "ldvkit.build_report(folder, out) (ldvkit.report is the package)")
        # imported here: the package stays light to import (build pulls numba, matplotlib, h5py)
        from .build import build_report
        return build_report(folder, out, **options)


sys.modules[__name__].__class__ = _CallablePackage
