"""Result objects of the analysis read like the summary.json dicts: ``result["field"]``; they print in one line.

The one-line reprs (shapes, units, the headline value) are built from the helpers here, so a result in a
notebook prints like ``ShotSet``'s instead of its arrays.
"""
from __future__ import annotations

import warnings
from dataclasses import fields

import numpy as np

__all__ = ["KeyAccess", "MapResult"]


class KeyAccess:
    """Mixin for dataclasses: ``result["name"]`` reads the field ``name``; ``keys()`` lists them."""

    def __getitem__(self, key):
        names = [f.name for f in fields(self)]
        if key in names:
            return getattr(self, key)
        raise KeyError(f"{key!r}; fields are {', '.join(names)}")

    def keys(self):
        return [f.name for f in fields(self)]


class MapResult(tuple):
    """A spectrum map that still unpacks as the tuple its function always returned.

    ``f, P = frequency_map(m)`` and ``t, k, P = wavenumber_map(m)`` work as before; the result also
    knows what its axes are (``.particles``, ``.mode``, ...), prints in one line and plots itself
    (``.plot()``).  Subclasses name their ``_fields`` (the tuple's items) and ``_extra`` (the
    keyword-only context kept beside them).
    """

    _fields: tuple = ()
    _extra: tuple = ()

    def __new__(cls, *items, **extra):
        if len(items) != len(cls._fields):
            raise TypeError(f"{cls.__name__} takes {len(cls._fields)} items ({', '.join(cls._fields)}), "
                            f"got {len(items)}")
        self = super().__new__(cls, items)
        for name in cls._extra:
            setattr(self, name, extra.pop(name, None))
        if extra:
            raise TypeError(f"{cls.__name__}: unexpected {', '.join(extra)}")
        return self

    def __getattr__(self, name):
        fl = type(self)._fields
        if name in fl:
            return self[fl.index(name)]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __reduce__(self):
        return (_rebuild, (type(self), tuple(self), {k: getattr(self, k) for k in self._extra}))


def _rebuild(cls, items, extra):
    return cls(*items, **extra)


# ---- repr helpers --------------------------------------------------------------------------------
def shape(a) -> str:
    """``"3x18x4001"`` for an array's shape (``"scalar"`` for 0-d)."""
    s = np.shape(a)
    return "x".join(str(n) for n in s) if s else "scalar"


def finite_range(a, scale=1.0, fmt=".3g", unit="") -> str:
    """``"lo..hi unit"`` of the finite values of ``a`` times ``scale`` (``"none finite"`` when there are none)."""
    x = np.asarray(a, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo, hi = np.nanmin(x) if x.size else np.nan, np.nanmax(x) if x.size else np.nan
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "none finite"
    u = f" {unit}" if unit else ""
    if lo == hi:
        return f"{lo * scale:{fmt}}{u}"
    return f"{lo * scale:{fmt}}..{hi * scale:{fmt}}{u}"


def int_range(a) -> str:
    """``"1..18"`` (or ``"4"``, or ``"none"``) for integer labels."""
    x = np.asarray(a).ravel()
    if x.size == 0:
        return "none"
    return f"{int(x.min())}" if x.min() == x.max() else f"{int(x.min())}..{int(x.max())}"


def pm(value, err, fmt=".3g", unit="") -> str:
    """``"672 ± 1.8 m/s"`` (the error left out when not finite)."""
    u = f" {unit}" if unit else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "n/a"
    if not np.isfinite(v):
        return "n/a"
    e = float(err) if err is not None else float("nan")
    return f"{v:{fmt}} ± {e:{fmt}}{u}" if np.isfinite(e) else f"{v:{fmt}}{u}"


def count(n, word) -> str:
    """``"1 repetition"``, ``"3 repetitions"``."""
    n = int(n)
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
