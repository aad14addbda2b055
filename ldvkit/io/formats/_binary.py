"""Shared machinery of the binary readers: quiet library calls, a real file for the libraries, uniform time axes.

The binary formats are parsed by the libraries made for them (RigolWFM, pyuff, scipy.io); this
module keeps their console chatter out of ldvkit's output, turns their exceptions into
:class:`~ldvkit.io.ShotReadError` naming the file, and builds each record's time axis from the
header's start and interval (t = t0 + k dt), never from a library's time array.
"""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
import warnings

import numpy as np

from ...shot import Shot
from .._common import OVER_RANGE, ShotReadError
from ._util import _meta

__all__ = ["quiet", "real_file", "uniform_time", "make_shot", "unit_name"]


@contextlib.contextmanager
def quiet(path, what: str):
    """Run a library call with stdout, stderr and warnings captured; its errors become ShotReadError.

    Yields a list that receives the captured text lines (to keep in ``meta.header["library_notes"]``).
    """
    out, err = io.StringIO(), io.StringIO()
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        try:
            yield notes
        except ShotReadError:
            raise
        except MemoryError as e:
            raise ShotReadError(path, f"{what} failed: the header asks for more memory than there is "
                                      "(a damaged or truncated file?)") from e
        except Exception as e:      # the parsers raise assorted errors (EOFError, ValueError, struct.error, ...)
            msg = str(e).replace("\n", " ").strip()
            raise ShotReadError(path, f"{what} failed ({type(e).__name__}: {msg[:300]}); the file looks "
                                      "truncated or damaged") from e
        finally:
            notes.extend(x.strip() for x in (out.getvalue() + err.getvalue()).splitlines() if x.strip())
            notes.extend(str(w.message) for w in caught)


@contextlib.contextmanager
def real_file(src):
    """A path on disk holding the raw bytes of `src` (the file itself, or a temporary copy of gunzipped data)."""
    if not src.path.lower().endswith(".gz") and os.path.isfile(src.path):
        yield src.path
        return
    base = os.path.basename(src.path)
    suffix = os.path.splitext(base[:-3] if base.lower().endswith(".gz") else base)[1]
    fd, name = tempfile.mkstemp(prefix="ldvkit-", suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(src.raw)
        yield name
    finally:
        os.unlink(name)


def uniform_time(path, n: int, t0: float, dt: float, what: str = "record") -> np.ndarray:
    """t = t0 + k dt, k = 0..n-1 (the header's start and interval), checked."""
    t0, dt = float(t0), float(dt)
    if not (np.isfinite(t0) and np.isfinite(dt) and dt > 0):
        raise ShotReadError(path, f"{what}: header start {t0!r} s, interval {dt!r} s; expected a finite start "
                                  "and a positive interval")
    if n < 1:
        raise ShotReadError(path, f"{what}: no samples (header or data empty; truncated file?)")
    t = t0 + np.arange(n, dtype=np.float64) * dt
    if n > 1 and not np.all(np.diff(t) > 0):
        raise ShotReadError(path, f"{what}: header start {t0!r} s, interval {dt!r} s; the interval is below the "
                                  "float64 resolution at that start (damaged header?)")
    return t


def make_shot(path, fmt, t, channels, units, header, record, n_records) -> Shot:
    """A Shot with over-range values (|x| >= 9.9e37) as +-inf and NaN refused."""
    chans = {}
    for name, a in channels.items():
        a = np.array(a, dtype=np.float64)
        if a.shape != t.shape:
            raise ShotReadError(path, f"channel {name!r} has {a.size} samples, the record {t.size}; expected one "
                                      "time axis for every channel")
        bad = np.isnan(a)
        if bad.any():
            raise ShotReadError(path, f"channel {name!r} has NaN at sample {int(np.argmax(bad))}, expected numbers")
        big = np.abs(a) >= OVER_RANGE
        if big.any():
            a[big] = np.copysign(np.inf, a[big])
        chans[name] = a
    return Shot(t, chans, dict(units), _meta(path, fmt, header, record, n_records))


_UNITS = {"v": "V", "a": "A", "w": "W", "u": "", "s": "s", "db": "dB", "hz": "Hz", "constant": "",
          "unknown": ""}


def unit_name(u) -> str:
    """A library unit enum (``UnitEnum.v``) or string as text (``V``, ``A``; ``""`` when unknown)."""
    name = getattr(u, "name", None)
    if name is None:
        name = str(u)
    return _UNITS.get(name.lower(), name)


def suffix(path) -> str:
    """Lower-case extension of `path`, ``.gz`` removed (``x.TRC.gz`` -> ``.trc``)."""
    base = os.path.basename(str(path)).lower()
    if base.endswith(".gz"):
        base = base[:-3]
    return os.path.splitext(base)[1]
