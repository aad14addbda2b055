"""Folder of shots -> HTML report, summary.json, figures and stitched HDF5.

The entry point is :func:`ldvkit.report.build.build_report` (also ``ldvkit.report(folder, out)``).
"""
