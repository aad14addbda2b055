"""Atomic outputs: the one place where ldvkit writes files and folders that must never be half-written.

A file is written to a temporary sibling (same folder, so the final ``os.replace`` is atomic on
POSIX and Windows) and renamed into place only after it was written completely; on any error the
temporary is removed and the previous file, if any, stays untouched.  ``tempfile`` creates private
files (0600) and folders (0700): outputs are given the permissions a normally created file or
folder would have (0666 / 0777 less the umask) before they are published.

A whole output folder is built in a temporary sibling (:func:`staging_dir`) and swapped in at once
(:func:`swap_in`); :func:`write_json` writes strict JSON (NaN and infinities as null). The report, ``ldvkit fit``
and the paper share these (this leaf module imports nothing of ldvkit).
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["umask", "default_permissions", "atomic_path", "atomic_write", "json_safe", "write_json", "staging_dir",
           "staged_output", "swap_in"]


def umask() -> int:
    """The process umask (read without changing it for longer than the call)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def default_permissions(path) -> None:
    """Give `path` (a file, or a folder and everything below it) the permissions of a newly
    created file (0666 less the umask) or folder (0777 less the umask)."""
    path = Path(path)
    mask = umask()
    if not path.is_dir():
        os.chmod(path, 0o666 & ~mask)
        return
    os.chmod(path, 0o777 & ~mask)
    for root, dirs, files in os.walk(path):
        for d in dirs:
            os.chmod(os.path.join(root, d), 0o777 & ~mask)
        for f in files:
            os.chmod(os.path.join(root, f), 0o666 & ~mask)


@contextlib.contextmanager
def atomic_path(path):
    """Context manager yielding a temporary path beside `path`; on a clean exit the temporary
    becomes `path` (``os.replace``), on an exception it is removed and `path` is untouched.

    Examples
    --------
    >>> import h5py                                          # doctest: +SKIP
    >>> with atomic_path("map.h5") as tmp, h5py.File(tmp, "w") as f:   # doctest: +SKIP
    ...     f["x"] = 1
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        default_permissions(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write(path, data: bytes | str) -> Path:
    """Write `data` (bytes, or text written as UTF-8) to `path` atomically; returns `path`."""
    path = Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def json_safe(obj):
    """A copy of ``obj`` that :func:`json.dumps` accepts with ``allow_nan=False``."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(obj, path) -> None:
    """Write ``json_safe(obj)`` to ``path`` atomically (:func:`atomic_write`)."""
    atomic_write(path, json.dumps(json_safe(obj), indent=1, allow_nan=False) + "\n")


def staging_dir(out: Path) -> Path:
    """A fresh temporary directory next to ``out`` (same file system, so renames are atomic).

    It is private (0700) while being written; give it :func:`ldvkit._files.default_permissions`
    before :func:`swap_in`, since a report is meant to be shared."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))


@contextlib.contextmanager
def staged_output(out: Path):
    """Write OUT's new contents in a :func:`staging_dir`, then publish them in one step.

    Yields the staging directory. On a normal exit it gets :func:`default_permissions` and is swapped in
    for ``out`` (:func:`swap_in`); on an error (or Ctrl-C) it is removed and ``out`` is left as it was.
    """
    staged = staging_dir(out)
    try:
        yield staged
        default_permissions(staged)
        swap_in(staged, out)
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise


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
