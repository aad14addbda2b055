"""Atomic outputs: the one place where ldvkit writes files and folders that must never be half-written.

A file is written to a temporary sibling (same folder, so the final ``os.replace`` is atomic on
POSIX and Windows) and renamed into place only after it was written completely; on any error the
temporary is removed and the previous file, if any, stays untouched.  ``tempfile`` creates private
files (0600) and folders (0700): outputs are given the permissions a normally created file or
folder would have (0666 / 0777 less the umask) before they are published.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["umask", "default_permissions", "atomic_path", "atomic_write"]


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
