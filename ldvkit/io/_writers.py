"""Writers of instrument-style CSV files (Keysight, Tektronix, PicoScope) for round trips and synthetic data.

Every writer puts the LDV channel first and the trigger channel second (then any other channels,
in the shot's order) and names them as the instrument would:

=============  =======================  ===========================================================
format         channel names            layout
=============  =======================  ===========================================================
keysight       ``1``, ``2``, ...        ``x-axis,1,2`` / ``second,Volt,Volt`` then data
tektronix      ``CH1``, ``CH2``, ...    4/5/6-series MSO CSV (key,value header, ``TIME,CH1,CH2``),
                                        one file per shot
tektronix-tds  ``CH1``, ``CH2``, ...    TDS/TBS one file per channel: ``F0000.CSV`` is written as
                                        ``F0000CH1.CSV``, ``F0000CH2.CSV`` (LDV first); metadata in
                                        columns 1-2, time and value in columns 4-5
picoscope      ``Channel A``, ...       ``Time,Channel A,Channel B`` / ``(ms),(V),(V)``, blank line
=============  =======================  ===========================================================

Over-range samples (+-inf) are written as the instrument writes them: ``9.9E37`` (Keysight,
Tektronix) or ``∞`` (PicoScope).  Values are the shortest text that reads back to the same float64;
PicoScope time is written in ms, so it round-trips to about 1e-16 s relative, not bit-exactly.
"""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from ..shot import Shot
from ._common import atomic_write

__all__ = ["write_text", "ordered_channels", "CHANNEL_NAMES", "format_keysight", "format_tektronix",
           "format_picoscope", "format_tektronix_tds", "tds_paths"]


def _letter(i):
    return "Channel " + chr(ord("A") + i)


#: Channel naming of each instrument writer: i (0-based, LDV first) -> name.
CHANNEL_NAMES = {"keysight": lambda i: str(i + 1), "tektronix": lambda i: f"CH{i + 1}",
                 "tektronix-tds": lambda i: f"CH{i + 1}", "picoscope": _letter}


def write_text(path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically, gzipped when the name ends in ``.gz``."""
    data = text.encode("utf-8")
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


def format_keysight(shot: Shot) -> str:
    """Keysight InfiniiVision CSV text of `shot`."""
    names = ordered_channels(shot)
    out = "x-axis," + ",".join(str(i + 1) for i in range(len(names))) + "\n"
    out += "second," + ",".join(_unit_word(shot.units[n]) for n in names) + "\n"
    cols = [_values(shot.time, "9.9E37")] + [_values(shot.channels[n], "9.9E37") for n in names]
    return out + _rows(cols)


def format_tektronix(shot: Shot) -> str:
    """Tektronix 4/5/6-series (MSO) CSV text of `shot`."""
    names = ordered_channels(shot)
    n = shot.n_samples
    dt = shot.sample_interval if n >= 2 else 0.0
    zero = -shot.t0 / dt if dt else 0.0
    head = [("Model", "ldvkit"), ("Label", ""), ("Waveform Type", "ANALOG"), ("Horizontal Units", "s"),
            ("Sample Interval", f"{dt!r}"), ("Record Length", str(n)), ("Zero Index", f"{zero!r}"),
            ("Vertical Units", ",".join(shot.units[c] for c in names))]
    out = "".join(f"{k},{v}\n" for k, v in head) + "\n"
    out += "Labels," + "," * (len(names) - 1) + "\n"
    out += "TIME," + ",".join(f"CH{i + 1}" for i in range(len(names))) + "\n"
    cols = [_values(shot.time, "9.9E37")] + [_values(shot.channels[c], "9.9E37") for c in names]
    return out + _rows(cols)


def format_picoscope(shot: Shot) -> str:
    """PicoScope 6/7 CSV text of `shot` (time in ms)."""
    names = ordered_channels(shot)
    out = "Time," + ",".join(_letter(i) for i in range(len(names))) + "\n"
    out += "(ms)," + ",".join(f"({shot.units[c]})" for c in names) + "\n\n"
    cols = [_values(shot.time * 1e3, "\u221e")] + [_values(shot.channels[c], "\u221e") for c in names]
    return out + _rows(cols)


def tds_paths(path, n: int) -> list[Path]:
    """Per-channel file names of a TDS export: ``F0000.CSV`` -> ``F0000CH1.CSV``, ... (``.gz`` kept)."""
    path = Path(path)
    name = path.name
    gz = name.lower().endswith(".gz")
    base = name[:-3] if gz else name
    stem, dot, ext = base.rpartition(".")
    if not dot:
        stem, ext = base, "CSV"
    return [path.with_name(f"{stem}CH{i + 1}.{ext}" + (name[-3:] if gz else "")) for i in range(n)]


def format_tektronix_tds(shot: Shot) -> list[str]:
    """Tektronix TDS one-channel CSV texts of `shot`, one per channel (LDV first)."""
    names = ordered_channels(shot)
    n = shot.n_samples
    dt = shot.sample_interval if n >= 2 else 0.0
    trig = int(round(-shot.t0 / dt)) if dt else 0
    times = _values(shot.time, "9.9E37")
    out = []
    for i, c in enumerate(names):
        head = [("Record Length", f"{n:.6e}"), ("Sample Interval", repr(dt)), ("Trigger Point", str(trig)),
                ("", ""), ("", ""), ("", ""), ("Source", f"CH{i + 1}"), ("Vertical Units", shot.units[c]),
                ("Horizontal Units", "s"), ("Model Number", "ldvkit")]
        if n < len(head):
            raise ValueError(f"{shot.label}: a TDS file needs at least {len(head)} samples for its metadata rows")
        vals = _values(shot.channels[c], "9.9E37")
        rows = [f"{head[j][0]},{head[j][1]},,{times[j]},{vals[j]}," if j < len(head) else f",,,{times[j]},{vals[j]},"
                for j in range(n)]
        out.append("\n".join(rows) + "\n")
    return out
