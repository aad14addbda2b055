"""The report's output folder: refuse unsafe places, build in a temporary sibling, swap atomically.

An output folder inside FOLDER is refused (DESIGN.md), and so are FOLDER itself, a folder that
contains FOLDER (replacing it would delete the data), and an existing folder that is neither
empty nor an earlier ldvkit report (so ``-o ~/Documents`` never deletes anything).  The new
report is written to ``.OUT.tmp-*`` next to OUT and swapped in with one ``renameat2``
exchange where Linux offers it (readers see the old or the new report, never a mix), else with
two renames; the previous report is then removed (:func:`ldvkit._files.staging_dir` and
:func:`ldvkit._files.swap_in`, shared with ``ldvkit fit``).
"""
from __future__ import annotations

import json
from pathlib import Path

from .._files import staging_dir, swap_in     # the atomic folder swap (fit.json/fit.html use it too)

__all__ = ["check_out", "staging_dir", "swap_in", "is_report_dir"]

REPORT_FILES = ("summary.json", "report.html")


def is_report_dir(path: Path) -> bool:
    """True when ``path`` holds an ldvkit report (a summary.json with ``ldvkit_version``)."""
    try:
        with open(Path(path) / "summary.json", encoding="utf-8") as f:
            return "ldvkit_version" in json.load(f)
    except (OSError, ValueError):
        return False


def check_out(folder, out) -> Path:
    """Validate OUT against FOLDER; returns the resolved OUT.

    Raises
    ------
    ValueError
        OUT is FOLDER, inside FOLDER or contains FOLDER; or OUT exists and is not a directory,
        or is a non-empty directory that is not an ldvkit report.
    """
    folder_r = Path(folder).resolve()
    out_r = Path(out).resolve()
    if out_r == folder_r or folder_r in out_r.parents:
        raise ValueError(f"output folder {out} is inside the shot folder {folder}; "
                         f"choose an OUT outside FOLDER (FOLDER is never modified)")
    if out_r in folder_r.parents:
        raise ValueError(f"output folder {out} contains the shot folder {folder}; replacing it would delete the "
                         f"data; choose another OUT")
    if out_r.exists() or out_r.is_symlink():
        if not out_r.is_dir():
            raise ValueError(f"output {out} exists and is not a directory")
        if any(out_r.iterdir()) and not is_report_dir(out_r):
            raise ValueError(f"output folder {out} exists, is not empty and holds no ldvkit report "
                             f"(no summary.json); refusing to replace it")
    return out_r
