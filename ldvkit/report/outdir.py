"""The report's output folder: refuse unsafe places, build in a temporary sibling, swap atomically.

An output folder inside FOLDER is refused (DESIGN.md), and so are FOLDER itself, a folder that
contains FOLDER (replacing it would delete the data), and an existing folder that is neither
empty nor an earlier ldvkit report (so ``-o ~/Documents`` never deletes anything).  The new
report is written to ``.OUT.tmp-*`` next to OUT and swapped in with one ``renameat2``
exchange where Linux offers it (readers see the old or the new report, never a mix), else with
two renames; the previous report is then removed.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import shutil
import tempfile
from pathlib import Path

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


def staging_dir(out: Path) -> Path:
    """A fresh temporary directory next to ``out`` (same file system, so renames are atomic).

    It is private (0700) while being written; give it :func:`ldvkit._files.default_permissions`
    before :func:`swap_in`, since a report is meant to be shared."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths with Linux renameat2(RENAME_EXCHANGE); False if unsupported."""
    if not hasattr(os, "uname") or os.uname().sysname != "Linux":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):      # EINVAL, ENOSYS, EOPNOTSUPP: file system or kernel without exchange
        return False
    raise OSError(err, f"cannot swap {a} into {b}: {os.strerror(err)}")


def swap_in(staged: Path, out: Path, *, exchange: bool = True) -> None:
    """Make ``staged`` become ``out``; an existing ``out`` is replaced and removed.

    Parameters
    ----------
    staged : Path
        The finished report directory (from :func:`staging_dir`).
    out : Path
        Destination.
    exchange : bool
        Try the atomic ``renameat2`` exchange first (Linux); otherwise rename the old report
        aside, rename the new one in, and put the old one back if that fails.
    """
    if not out.exists():
        os.replace(staged, out)
        return
    if exchange and _exchange(staged, out):
        shutil.rmtree(staged)        # now holds the previous report
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rmdir(old)
    os.replace(out, old)
    try:
        os.replace(staged, out)
    except OSError:
        os.replace(old, out)
        raise
    shutil.rmtree(old)
