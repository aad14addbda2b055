"""PicoScope 6/7 CSV exports: detection, reader, writer."""
from __future__ import annotations

import io as _io
import struct

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_time, parse_block
from ._binary import make_shot, quiet, suffix, uniform_time
from ._util import _meta, ordered_channels, _rows, _sniff_sep, time_factor, _units_row, _values, _volts


def read_picoscope(path, text, **options) -> list[Shot]:
    """PicoScope 6/7 CSV: ``Time,Channel A,...`` / ``(ms),(V),...``, optional blank line, data.

    Localized exports with ``;`` separators and decimal commas are read; the time unit is converted
    to s and mV/uV channels to V.  Over-range samples (``∞``, ``-∞``, ``Infinity``) load as +-inf.
    """
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    sep = _sniff_sep(lines[0])
    names = [x.strip() for x in lines[0].split(sep)]
    while names and not names[-1]:
        names.pop()
    if len(lines) < 2:
        raise ShotReadError(path, "expected a units line such as (ms),(V) after the column names", line=2)
    units = [x.strip() for x in lines[1].split(sep)][:len(names)]
    if len(units) != len(names) or not all(u.startswith("(") and u.endswith(")") for u in units):
        raise ShotReadError(path, f"units line {lines[1][:80]!r}, expected one '(unit)' per column "
                                  f"({len(names)} columns)", line=2)
    units = [u[1:-1] for u in units]
    first = 2
    while first < len(lines) and not lines[first].strip():
        first += 1
    if first >= len(lines):
        raise ShotReadError(path, "no data lines after the units line", line=first + 1)
    # The decimal mark of a ';'-separated (localized) export: a comma in any of the first data rows (the first
    # row alone can hold no mark at all, e.g. a time of 1e-09 ms).
    decimal = "," if sep != "," and any("," in ln for ln in lines[first:first + 64]) else "."
    n_fields = max(lines[first].count(sep) + 1, len(names))
    data = parse_block(path, lines[first:], first + 1, n_fields, range(len(names)), sep=sep, decimal=decimal,
                       names=names, named=len(names))
    t = data[:, 0] * time_factor(units[0], path, 2)
    check_time(path, t, first + 1)
    ch, un = {}, {}
    for j, c in enumerate(names[1:], start=1):
        u, k = _volts(units[j])
        ch[c] = data[:, j] * k
        un[c] = u
    header = {"units": ",".join(units), "separator": sep, "decimal": decimal}
    return [Shot(t, ch, un, _meta(path, "picoscope", header))]


def detect(lines) -> bool:
    """A ``(unit)`` row under the column names."""
    return len(lines) > 1 and _units_row(lines[1])


# ---------------------------------------------------------------------------------------- writer
def _letter(i):
    return "Channel " + chr(ord("A") + i)


def format_picoscope(shot: Shot) -> str:
    """PicoScope 6/7 CSV text of `shot` (time in ms)."""
    names = ordered_channels(shot)
    out = "Time," + ",".join(_letter(i) for i in range(len(names))) + "\n"
    out += "(ms)," + ",".join(f"({shot.units[c]})" for c in names) + "\n\n"
    cols = [_values(shot.time * 1e3, "\u221e")] + [_values(shot.channels[c], "\u221e") for c in names]
    return out + _rows(cols)


# ---------------------------------------------------------------------------------------- PicoScope .mat / .psdata
def _mat4_head(raw: bytes) -> bool:
    """A MATLAB v4 matrix header (little or big endian): type MOPT, rows, cols, imag flag, name length + name."""
    if len(raw) < 21:
        return False
    for fmt in ("<5i", ">5i"):
        typ, mrows, ncols, imagf, namlen = struct.unpack(fmt, raw[:20])
        m, o, p, t = typ // 1000, (typ // 100) % 10, (typ // 10) % 10, typ % 10
        if 0 <= typ < 5000 and o == 0 and p <= 5 and t <= 2 and (m == 0) == (fmt == "<5i") and imagf in (0, 1) \
                and mrows >= 0 and ncols >= 0 and 1 < namlen <= 64 and len(raw) >= 20 + namlen:
            name = raw[20:20 + namlen]
            return name[-1:] == b"\x00" and name[:-1].isascii() and name[:-1].decode("ascii").isidentifier()
    return False


def sniff_mat(raw: bytes, path) -> bool:
    """A MAT-file: version 4 (PicoScope's export, no magic: a valid first matrix header) or a v5 text header."""
    return raw[:19] == b"MATLAB 5.0 MAT-file" or _mat4_head(raw)


def read_mat(src, **options) -> list[Shot]:
    """PicoScope 6/7 MATLAB export (``.mat``, version 4): arrays ``A``..``H``, ``Tstart``, ``Tinterval``, ``Length``.

    One record (PicoScope writes one file per buffer: ``/b all`` numbers them); channels named
    ``Channel A``.. as in PicoScope's CSV.  t = Tstart + k Tinterval; ``Length`` must equal every channel's
    length.  An ETS export with a time array ``T`` instead is read with T as the time axis.  A MAT file
    states no units: V is assumed (PicoScope's export of a voltage range), noted in
    ``meta.header["units_note"]``.
    """
    import scipy.io  # lazy: scipy.io (~0.3 s) only when a MAT file is read

    path = src.path
    with quiet(path, "reading the MAT file (scipy.io.loadmat)") as notes:
        m = scipy.io.loadmat(_io.BytesIO(src.raw), squeeze_me=False)
    keys = sorted(k for k in m if not k.startswith("__"))
    letters = [k for k in keys if len(k) == 1 and "A" <= k <= "H"]
    if not letters:
        raise ShotReadError(path, f"MAT file holds {keys}, no channel arrays A..H; expected a PicoScope export "
                                  "(A, B, ..., Tstart, Tinterval, Length)")

    def scalar(key):
        v = np.asarray(m[key], dtype=np.float64).ravel()
        if v.size != 1:
            raise ShotReadError(path, f"MAT variable {key} has {v.size} values, expected one")
        return float(v[0])

    channels = {}
    for k in letters:
        a = np.asarray(m[k])
        if a.ndim != 2 or min(a.shape) != 1 or not np.isrealobj(a):
            raise ShotReadError(path, f"MAT variable {k} has shape {a.shape}, expected a real column of samples")
        channels[f"Channel {k}"] = a.ravel().astype(np.float64)
    n = {c: a.size for c, a in channels.items()}
    if len(set(n.values())) != 1:
        raise ShotReadError(path, f"channels have different lengths {n}; expected one time axis")
    size = next(iter(n.values()))
    header = {"variables": ",".join(keys), "units_note": "a PicoScope MAT file states no units; V assumed"}
    if "Tstart" in m and "Tinterval" in m:
        t0, dt = scalar("Tstart"), scalar("Tinterval")
        if "Length" in m and scalar("Length") != size:
            raise ShotReadError(path, f"Length {scalar('Length'):g} but the channels hold {size} samples "
                                      "(truncated file?)")
        t = uniform_time(path, size, t0, dt)
        header.update(Tstart=repr(t0), Tinterval=repr(dt))
    elif "T" in m:
        t = np.asarray(m["T"], dtype=np.float64).ravel()
        if t.size != size:
            raise ShotReadError(path, f"time array T has {t.size} values, the channels {size}")
        check_time(path, t, None, column=None)
    else:
        raise ShotReadError(path, f"MAT file holds {keys}: no Tstart/Tinterval (or T) time variables; expected a "
                                  "PicoScope export")
    if notes:
        header["library_notes"] = list(notes)
    return [make_shot(path, "picoscope-mat", t, channels, {c: "V" for c in channels}, header, 1, 1)]


def sniff_psdata(raw: bytes, path) -> bool:
    """PicoScope's own ``.psdata`` / ``.pssettings`` files, by name."""
    return suffix(path) in (".psdata", ".pssettings")


def read_psdata(src, **options) -> list[Shot]:
    """Refuse a ``.psdata`` file, with the PicoScope command that converts it."""
    raise ShotReadError(src.path, "PicoScope .psdata file: its format is PicoScope's own; convert it to MATLAB files "
                                  "with PicoScope ('picoscope /c file.psdata /f mat /b all', one .mat per buffer) "
                                  "and read the .mat files")
