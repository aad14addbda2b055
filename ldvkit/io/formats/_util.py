"""Helpers shared by the format modules: units, metadata, header numbers, separators, text writing."""
from __future__ import annotations

import gzip
import re
from pathlib import Path

import numpy as np

from ...shot import Shot, ShotMeta
from .._common import ShotReadError, atomic_write, parse_number

__all__ = ["time_factor", "write_text", "ordered_channels"]

_TIME_UNITS = {"s": 1.0, "sec": 1.0, "second": 1.0, "seconds": 1.0, "ms": 1e-3, "us": 1e-6, "\u00b5s": 1e-6,
               "\u03bcs": 1e-6, "ns": 1e-9, "ps": 1e-12, "ks": 1e3, "min": 60.0}
_VOLT_UNITS = {"v": ("V", 1.0), "volt": ("V", 1.0), "volts": ("V", 1.0), "voltage": ("V", 1.0), "mv": ("V", 1e-3),
               "uv": ("V", 1e-6), "\u00b5v": ("V", 1e-6), "\u03bcv": ("V", 1e-6), "kv": ("V", 1e3)}


def time_factor(unit: str, path=None, line=None) -> float:
    """Seconds per `unit` (``s``, ``ms``, ``us``/``µs``, ``ns``, ``ps``); ShotReadError otherwise."""
    u = unit.strip()
    if u in _TIME_UNITS:
        return _TIME_UNITS[u]
    if u.lower() in _TIME_UNITS:
        return _TIME_UNITS[u.lower()]
    raise ShotReadError(path, f"time unit {unit!r} not understood, expected one of s, ms, us, ns, ps", line=line)


def _volts(unit: str) -> tuple[str, float]:
    u = unit.strip()
    return _VOLT_UNITS.get(u.lower(), (u, 1.0))


def _meta(path, fmt, header, record=None, n_records=1):
    src = str(path) if n_records == 1 else f"{path}#{record}"
    return ShotMeta(source=src, format=fmt, record=record if n_records > 1 else None, header=header)


def _num(path, key, value, line, decimal="."):
    try:
        return parse_number(value, decimal)
    except ValueError:
        raise ShotReadError(path, f"header {key} = {value!r}, expected a number", line=line) from None



def _seconds(path, key, value, line):
    """``-25s``, ``2e-06s``, ``500ms``, ``2us`` as seconds."""
    m = re.match(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(s|ms|us|\u00b5s|ns|ps)?$", value.strip())
    if not m:
        raise ShotReadError(path, f"{key} = {value!r}, expected a time such as -25s or 2e-06s", line=line)
    return float(m.group(1)) * _TIME_UNITS[m.group(2) or "s"]



def _sniff_sep(line: str) -> str:
    for s in ("\t", ";"):
        if s in line:
            return s
    return ","



def _units_row(line: str) -> bool:
    """A PicoScope units row: every field ``(unit)`` (``(ms),(V)``, ``(s);(v)``), in any language."""
    sep = "\t" if "\t" in line else (";" if ";" in line else ",")
    f = [x.strip() for x in line.split(sep)]
    while f and not f[-1]:
        f.pop()
    return len(f) >= 2 and all(len(x) >= 2 and x[0] == "(" and x[-1] == ")" for x in f)


# ---------------------------------------------------------------------------------------- text writing
def write_text(path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically, gzipped when the name ends in ``.gz``."""
    data = text.encode("utf-8")
    if str(path).lower().endswith(".gz"):
        data = gzip.compress(data, compresslevel=6, mtime=0)
    return atomic_write(path, data)


def write_bytes(path, data: bytes) -> Path:
    """Write `data` to `path` atomically, gzipped when the name ends in ``.gz``."""
    if str(path).lower().endswith(".gz"):
        data = gzip.compress(data, compresslevel=6, mtime=0)
    return atomic_write(path, data)


def ordered_channels(shot: Shot) -> list[str]:
    """Channel names of `shot`, LDV first and trigger second (when set), then the others in order."""
    names = list(shot.channels)
    first = [n for n in (shot.meta.ldv_channel, shot.meta.trigger_channel) if n is not None]
    for n in first:
        shot.channel(n, "LDV" if n == shot.meta.ldv_channel else "trigger")   # KeyError when absent
    return list(dict.fromkeys(first + names))


def _values(a, over: str) -> list[str]:
    a = np.asarray(a, dtype=np.float64)
    if np.isnan(a).any():
        raise ValueError(f"NaN at sample {int(np.argmax(np.isnan(a)))}; instrument files hold numbers")
    out = [repr(x) for x in a.tolist()]
    if np.isinf(a).any():
        for i in np.flatnonzero(np.isinf(a)):
            out[i] = over if a[i] > 0 else "-" + over
    return out


def _rows(cols, sep=",") -> str:
    return "\n".join(sep.join(r) for r in zip(*cols)) + "\n"


def _unit_word(u: str) -> str:
    return {"V": "Volt", "A": "Ampere", "s": "second"}.get(u, u)
