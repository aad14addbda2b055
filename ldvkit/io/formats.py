"""Readers of instrument exports: Tektronix, Keysight, Rigol, Siglent, PicoScope, LeCroy, generic CSV, LVM, TDMS.

Each ``read_<format>(path, text, **options)`` returns a list of :class:`~ldvkit.shot.Shot` (one per
record) with time in seconds, channels named as the instrument names them and the raw header
key/values in ``meta.header``.  Units stated in the header are converted: time to s; ``mV``/``uV``
channels (PicoScope, any reader) to V, so every volt channel is in V (other units, ``A``, ``g``,
``Binary``, are kept as written).  A sample interval stated in the header is checked against the time
column (relative tolerance 1e-3); a stated record length against the number of rows.

Channel names (those ``experiment.toml``'s ``[ldv] channel`` / ``[trigger] channel`` refer to):

=================  ==========================================================================
format             channel names
=================  ==========================================================================
tektronix-tds      the ``Source`` line (``CH1``, ``MATH``, ``REFA``); one file per channel
tektronix-mso      the column header (``CH1``, ``REF7``, ...); FastFrame: one record per frame
keysight           InfiniiVision: the first-row labels (``1``, ``2``); Infiniium: the title
                   (``Channel 2`` -> ``2``), one record per segment
rigol              ``CH1``.. (column header, a ``(V)`` suffix removed)
siglent            the ``Source`` line (``CH1``, ``CH2``), else the ``CHn:`` header prefixes
picoscope          ``Channel A``.. as written, localized too (``Kanal A``; surrounding spaces removed)
lecroy             ``Ampl``, ``Ampl1``.. (the column header; LeCroy CSV states no unit: V is assumed)
generic-csv        the column header (see :func:`read_generic`)
labview-lvm        the column names of the segment (unit from ``Y_Unit_Label``); channels with
                   ``Samples 0`` are left out and listed in ``meta.header["empty_channels"]``
tdms               the TDMS channel names (one record per group)
=================  ==========================================================================

Not supported (a :class:`ShotReadError` names the file, line and what was expected): Rigol
alternate-trigger CSV (one time column per channel), LeCroy histogram/other non-waveform CSV, binary
formats (``.wfm``, ``.trc``, ``.bin``, ``.isf``: export CSV instead).
"""
from __future__ import annotations

import io
import re

import numpy as np

from ..shot import Shot, ShotMeta
from ._common import (ShotReadError, check_interval, check_time, parse_block, parse_number, split_lines,
                      OVER_RANGE)

__all__ = ["read_tektronix_tds", "read_tektronix_mso", "read_keysight", "read_rigol", "read_picoscope",
           "read_lecroy", "read_generic", "read_lvm", "read_tdms", "read_siglent", "time_factor", "rigol_layout",
           "is_infiniium", "is_siglent", "uniform_from_rounded"]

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


# ---------------------------------------------------------------------------------------- Tektronix TDS
def _tek_records(path, fmt, t, channels, units, header, where, *, record_length, interval, frames, first_line,
                 column=1):
    """Tektronix shots from a parsed file: one, or one per FastFrame frame (``FastFrame Count`` > 1).

    A FastFrame CSV holds the frames one after another (``FastFrame Count`` x ``Record Length`` rows), each
    with its own time column (relative to its own trigger): every frame is checked and becomes a record.
    """
    rows = t.size
    n_fr = 1
    if frames is not None:
        n_fr = _num(path, "FastFrame Count", frames, where.get("FastFrame Count"))
        if n_fr != int(n_fr) or n_fr < 1:
            raise ShotReadError(path, f"FastFrame Count {frames!r}, expected a positive integer",
                                line=where.get("FastFrame Count"))
        n_fr = int(n_fr)
    if record_length is not None:
        size = _num(path, "Record Length", record_length, where["Record Length"])
        if size * n_fr != rows:
            what = f"FastFrame Count {n_fr} x Record Length {record_length}" if n_fr > 1 else \
                f"Record Length {record_length}"
            raise ShotReadError(path, f"{what} but {rows} data rows (truncated file?)", line=where["Record Length"])
        size = int(size)
    else:
        if rows % n_fr:
            raise ShotReadError(path, f"{rows} data rows do not divide into FastFrame Count {n_fr} frames",
                                line=where.get("FastFrame Count"))
        size = rows // n_fr
    shots = []
    for k in range(n_fr):
        sl = slice(k * size, (k + 1) * size)
        tk = t[sl].copy()
        check_time(path, tk, first_line + k * size, column=column)
        if interval is not None:
            check_interval(path, tk, _num(path, "Sample Interval", interval, where["Sample Interval"]),
                           line=where["Sample Interval"])
        shots.append(Shot(tk, {c: a[sl].copy() if n_fr > 1 else a for c, a in channels.items()}, dict(units),
                          _meta(path, fmt, header, k + 1, n_fr)))
    return shots


def read_tektronix_tds(path, text, **options) -> list[Shot]:
    """Tektronix TDS/TBS one-channel CSV: metadata in columns 1-2, time and value in columns 4-5.

    Checks ``Record Length`` against the rows and ``Sample Interval`` against the time column (DPO/MSO
    5000/7000 FastFrame files: ``FastFrame Count`` frames of ``Record Length`` rows, one record each);
    the channel is named by the ``Source`` line (``CH1``) with the ``Vertical Units`` unit.
    """
    lines = split_lines(text)
    n_fields = lines[0].count(",") + 1
    if n_fields < 5:
        raise ShotReadError(path, f"{n_fields} fields, expected at least 5 (Tektronix TDS layout)", line=1)
    header, where = {}, {}
    for i, ln in enumerate(lines):
        f = ln.split(",", 2)
        if len(f) >= 2 and f[0].strip():
            k = f[0].strip()
            header[k] = f[1].strip()
            where[k] = i + 1
    data = parse_block(path, lines, 1, n_fields, (3, 4), names=("time", "value"), named=5)
    t = data[:, 0] * time_factor(header.get("Horizontal Units", "s"), path, where.get("Horizontal Units"))
    name = header.get("Source")
    if not name:
        raise ShotReadError(path, "no Source line naming the channel (expected e.g. 'Source,CH1')")
    unit, k = _volts(header.get("Vertical Units", "V"))
    return _tek_records(path, "tektronix-tds", t, {name: data[:, 1] * k}, {name: unit}, header, where,
                        record_length=header.get("Record Length"), interval=header.get("Sample Interval"),
                        frames=header.get("FastFrame Count"), first_line=1, column=4)


# ---------------------------------------------------------------------------------------- Tektronix MSO
def read_tektronix_mso(path, text, **options) -> list[Shot]:
    """Tektronix 4/5/6-series and MSO/DPO2000-4000 CSV: ``key,value`` header, then ``TIME,CH1,...`` and data.

    A file of several channels repeats each header value once per channel (``Sample Interval,4e-09,4e-09``,
    ``Vertical Units,V,A``); firmware may end every row with a comma.  Time keys (``Horizontal Units``,
    ``Sample Interval``, ``Record Length``) must agree across channels; ``Vertical Units`` gives each channel
    its unit.  ``Record Length`` and ``Sample Interval`` are checked; a ``FastFrame Count`` N > 1 splits the
    rows into N records (frames) of ``Record Length`` rows.  ``Zero Index`` (fractional) is kept in
    ``meta.header`` (t0 = -Zero Index * Sample Interval for a record that starts before the trigger).
    """
    lines = split_lines(text)
    header, where, values = {}, {}, {}
    hdr = None
    for i, ln in enumerate(lines):
        f = [x.strip() for x in ln.split(",")]
        if f[0].upper() == "TIME":
            hdr = i
            break
        if f[0]:
            vals = [x for x in f[1:] if x]
            header[f[0]] = ",".join(vals)
            values[f[0]] = vals
            where[f[0]] = i + 1
    if hdr is None:
        raise ShotReadError(path, "no 'TIME,CH1,...' column header line found (Tektronix 4/5/6 CSV)")
    names = [x.strip() for x in lines[hdr].split(",")]
    while names and not names[-1]:
        names.pop()
    chans = names[1:]
    if not chans or any(not c for c in chans):
        raise ShotReadError(path, f"column header {lines[hdr]!r}, expected TIME and channel names", line=hdr + 1)
    if len(set(chans)) != len(chans):
        raise ShotReadError(path, f"column header {lines[hdr]!r} names a channel twice; expected distinct names "
                                  "(a FastFrame or multi-record layout is not supported)", line=hdr + 1)

    def one(key, default=None):
        """The single value of a time key; per-channel copies must agree."""
        vals = values.get(key)
        if not vals:
            return default
        if len(set(vals)) > 1:
            raise ShotReadError(path, f"{key} differs between channels ({', '.join(vals)}); expected one time axis "
                                      "for every channel of the file", line=where[key])
        return vals[0]

    n_fields = max(lines[hdr + 1].count(",") + 1 if hdr + 1 < len(lines) else 0, len(names))
    data = parse_block(path, lines[hdr + 1:], hdr + 2, n_fields, range(len(names)), names=names, named=len(names))
    t = data[:, 0] * time_factor(one("Horizontal Units", "s"), path, where.get("Horizontal Units"))
    vu = values.get("Vertical Units") or ["V"]
    if len(vu) == 1:
        vu = vu * len(chans)
    if len(vu) != len(chans):
        raise ShotReadError(path, f"Vertical Units lists {len(vu)} units for {len(chans)} channels",
                            line=where.get("Vertical Units"))
    channels, units = {}, {}
    for j, c in enumerate(chans):
        u, k = _volts(vu[j])
        channels[c] = data[:, j + 1] * k
        units[c] = u
    return _tek_records(path, "tektronix-mso", t, channels, units, header, where, record_length=one("Record Length"),
                        interval=one("Sample Interval"), frames=one("FastFrame Count"), first_line=hdr + 2)


# ---------------------------------------------------------------------------------------- Keysight
_INFINIIUM_LABEL_RE = re.compile(r"^\s*([A-Za-z][^:,]*?)\s*:+\s*(.*)$")


def is_infiniium(lines) -> bool:
    """Whether the first lines are an Infiniium 'header on' CSV (``XInc:`` / ``XOrg:`` label rows)."""
    labels = set()
    for ln in lines[:40]:
        m = _INFINIIUM_LABEL_RE.match(ln.split(",")[0] if ln.split(",")[0].strip() else "")
        if m:
            labels.add(m.group(1))
    return {"XInc", "XOrg", "Points"} <= labels


def _read_infiniium(path, lines) -> list[Shot]:
    """Infiniium 'waveform with header' CSV (one record per segment); see :func:`read_keysight`."""
    rows, where, title = {}, {}, None
    units_seen = []
    i = 0
    while i < len(lines):
        f = [x.strip() for x in lines[i].split(",")]
        first = f[0]
        try:
            parse_number(first)
            break                   # first data row
        except ValueError:
            pass
        m = _INFINIIUM_LABEL_RE.match(first) if first else None
        if m:
            key = m.group(1)
            vals = ([m.group(2).strip()] if m.group(2).strip() else []) + [x for x in f[1:]]
            while vals and not vals[-1]:
                vals.pop()
            if key == "Units":          # 'Units:' rows: the X units row comes first, then the Y units row
                units_seen.append((vals, i + 1))
                key = "XUnits" if len(units_seen) == 1 else "YUnits"
            rows.setdefault(key, vals)
            where.setdefault(key, i + 1)
        elif title is None and any(f):
            title = [x for x in f if x]     # ',Channel 1,Channel 1' or 'Channel 2'
        i += 1
    first_data = i
    if first_data >= len(lines):
        raise ShotReadError(path, "no data rows after the Infiniium header", line=len(lines))

    def vals_of(key, conv=None, required=True):
        v = rows.get(key)
        if not v:
            if required:
                raise ShotReadError(path, f"Infiniium header lacks '{key}:', expected it among the label rows",
                                    line=first_data)
            return None
        return [conv(key, x) for x in v] if conv else v

    def num(key, x):
        return _num(path, key, x, where.get(key))

    points = vals_of("Points", num)
    xinc = vals_of("XInc", num)
    xorg = vals_of("XOrg", num)
    n_seg = len(points)
    if len(set(points)) != 1 or points[0] != int(points[0]) or points[0] < 1:
        raise ShotReadError(path, f"Points {rows['Points']}, expected one positive sample count for every segment",
                            line=where["Points"])
    if len(xinc) not in (1, n_seg) or len(xorg) not in (1, n_seg):
        raise ShotReadError(path, f"XInc/XOrg give {len(xinc)}/{len(xorg)} values for {n_seg} segments",
                            line=where["XInc"])
    xinc, xorg = xinc * (n_seg // len(xinc)), xorg * (n_seg // len(xorg))
    xu = (vals_of("XUnits", required=False) or ["Second"])[0]
    yu = (vals_of("YUnits", required=False) or ["Volt"])[0]
    tf = time_factor(xu, path, where.get("XUnits"))
    unit, k_v = _volts(yu)
    nf = lines[first_data].count(",") + 1
    while nf > 1 and not lines[first_data].split(",")[nf - 1].strip():
        nf -= 1
    if nf == 2 * n_seg:
        xy = True
    elif nf == n_seg:
        xy = False
    else:
        raise ShotReadError(path, f"{nf} fields, expected {n_seg} (values) or {2 * n_seg} (time,value pairs) for "
                                  f"{n_seg} segment(s) of the header", line=first_data + 1)
    data = parse_block(path, lines[first_data:], first_data + 1, nf, range(nf))
    npts = int(points[0])
    if data.shape[0] != npts:
        raise ShotReadError(path, f"Points {npts} but {data.shape[0]} data rows (truncated file?)",
                            line=where["Points"])
    label = title[0] if title else "Channel 1"
    name = label[len("Channel "):].strip() if label.startswith("Channel ") else label
    header = {key: ",".join(v) for key, v in rows.items()}
    if title:
        header["title"] = ",".join(title)
    shots = []
    for k in range(n_seg):
        if xy:
            t = data[:, 2 * k] * tf
            check_time(path, t, first_data + 1, column=2 * k + 1)
            check_interval(path, t, xinc[k] * tf, what="XInc", line=where["XInc"])
            v = data[:, 2 * k + 1]
        else:
            if not xinc[k] > 0:
                raise ShotReadError(path, f"XInc {xinc[k]!r}, expected a positive interval", line=where["XInc"])
            t = (xorg[k] + np.arange(npts) * xinc[k]) * tf
            v = data[:, k]
        h = dict(header)
        if n_seg > 1:
            h["segment"] = k + 1
        shots.append(Shot(t, {name: v * k_v}, {name: unit}, _meta(path, "keysight", h, k + 1, n_seg)))
    return shots


def read_keysight(path, text, **options) -> list[Shot]:
    """Keysight/Agilent oscilloscope CSV: InfiniiVision and Infiniium.

    InfiniiVision: ``x-axis,1,2`` / ``second,Volt,Volt`` then data rows; channels named by the first-row
    labels (``1``, ``2``), engineering exponents and ``+`` signs accepted, 9.9E+37 is over-range.

    Infiniium 'header on' CSV: label rows ``Revision:``, ``Points:``, ``XInc:``, ``XOrg:``, ``Units:`` (X
    then Y), ... with one value per segment (a ``Key:value`` single-column form is accepted too), an
    optional title row (``,Channel 1``), then data rows of values (t = XOrg + n XInc) or time,value pairs,
    one pair per segment.  Each segment is one record; the channel is named by the title with
    ``Channel `` removed (``1``, as InfiniiVision names it; ``1`` when there is no title).
    """
    lines = split_lines(text)
    if lines and not lines[0].lower().startswith("x-axis") and is_infiniium(lines):
        return _read_infiniium(path, lines)
    if len(lines) < 3:
        raise ShotReadError(path, "expected the 'x-axis,...' line, a units line and data", line=len(lines))
    names = [x.strip() for x in lines[0].split(",")]
    while names and not names[-1]:
        names.pop()
    units = [x.strip() for x in lines[1].split(",")][:len(names)]
    if len(units) != len(names):
        raise ShotReadError(path, f"units line has {len(units)} fields, expected {len(names)}", line=2)
    n_fields = lines[2].count(",") + 1
    if n_fields < len(names):
        n_fields = len(names)
    data = parse_block(path, lines[2:], 3, n_fields, range(len(names)), names=names, named=len(names))
    t = data[:, 0] * time_factor(units[0], path, 2)
    check_time(path, t, 3)
    ch, un = {}, {}
    for j, c in enumerate(names[1:], start=1):
        u, k = _volts(units[j])
        ch[c] = data[:, j] * k
        un[c] = u
    return [Shot(t, ch, un, _meta(path, "keysight", {"x-axis": ",".join(names[1:]), "units": ",".join(units)}))]


# ---------------------------------------------------------------------------------------- Rigol
_RIGOL_CHANNEL_RE = re.compile(r"^(CH\d+|MATH\d*|M\d+|D\d+|REF\d*|R\d+)\((?P<u>[^)]*)\)$")
_RIGOL_MEMORY_RE = re.compile(r"^\s*(?P<k>t0|tInc)\s*=\s*(?P<v>\S+?)\s*$", re.IGNORECASE)


def rigol_layout(first: str, second: str | None) -> str | None:
    """Which Rigol CSV layout the first two lines show (None when none).

    ``"start-increment"`` (``X,CH1,..,Start,Increment``), ``"x-second"`` (DS1000E ``X,CH1`` / ``Second,Volt``),
    ``"alternate"`` (``X(CH1),CH1,X(CH2),CH2``), ``"time-column"`` (``Time(s),CH1(V)``), ``"memory"``
    (``CH1(V),t0 = -25s, tInc = 2e-06s,``).
    """
    f = [x.strip() for x in first.split(",")]
    while f and not f[-1]:
        f.pop()
    if not f:
        return None
    if f[0] == "X" and "Start" in f and "Increment" in f:
        return "start-increment"
    sec = [x.strip().lower() for x in second.split(",")] if second is not None else []
    if f[0].startswith("X(") and f[0].endswith(")"):
        return "alternate"
    if f[0] == "X" and len(f) >= 2 and sec and sec[0] in ("second", "seconds", "s"):
        return "x-second"
    rest = [c for c in f[1:] if not _RIGOL_MEMORY_RE.match(c)]
    if f[0].lower() in ("time(s)", "time(ms)", "time(us)", "time(ns)") and rest and \
            all(_RIGOL_CHANNEL_RE.match(c) for c in rest):
        return "time-column"
    if any(_RIGOL_MEMORY_RE.match(c) for c in f) and _RIGOL_CHANNEL_RE.match(f[0]) and \
            all(_RIGOL_CHANNEL_RE.match(c) for c in rest):
        return "memory"
    return None


def _rigol_fields(path, names, skip=0):
    """Channel names, units and the t0 / tInc values (None when absent) of a Rigol header row."""
    chans, units, found = [], [], {"t0": [], "tinc": []}
    for j, c in enumerate(names[skip:], start=skip):
        m = _RIGOL_MEMORY_RE.match(c)
        if m:
            found[m.group("k").lower()].append(_seconds(path, m.group("k"), m.group("v"), 1))
            continue
        cm = _RIGOL_CHANNEL_RE.match(c)
        if not cm:
            raise ShotReadError(path, f"header field {j + 1} {c!r}, expected a channel such as CH1(V) or "
                                      "t0 = ... / tInc = ...", line=1, column=j + 1)
        chans.append(c[:c.index("(")])
        units.append(cm.group("u"))
    out = []
    for key, label in (("t0", "t0"), ("tinc", "tInc")):
        vals = found[key]
        if len(set(vals)) > 1:
            raise ShotReadError(path, f"channels give different {label} values {vals}; expected one time axis", line=1)
        out.append(vals[0] if vals else None)
    return chans, units, out[0], out[1]


def _seconds(path, key, value, line):
    """``-25s``, ``2e-06s``, ``500ms``, ``2us`` as seconds."""
    m = re.match(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(s|ms|us|\u00b5s|ns|ps)?$", value.strip())
    if not m:
        raise ShotReadError(path, f"{key} = {value!r}, expected a time such as -25s or 2e-06s", line=line)
    return float(m.group(1)) * _TIME_UNITS[m.group(2) or "s"]


def uniform_from_rounded(path, t: np.ndarray, first_line: int, *, column: int = 1):
    """A uniform time axis from a time column printed with too few digits (repeated values).

    Rigol DS1000E (3 significant digits) and MSO5000 'Save Screen' (5 digits) print times so coarsely that
    neighbouring samples share a value.  When the column never goes backwards and a straight line
    t0 + n dt fits every printed value within half the print step (the largest step between distinct
    printed values), the fitted axis is returned with a note; otherwise the column is returned unchanged
    (and :func:`check_time` reports the repeat).

    Returns
    -------
    t : ndarray
    note : str or None
        What was done, for ``meta.header["time_axis"]``.
    """
    if t.size < 3 or not np.all(np.isfinite(t)):
        return t, None
    d = np.diff(t)
    if np.any(d < 0) or not np.any(d == 0) or not np.any(d > 0):
        return t, None
    n = np.arange(t.size, dtype=np.float64)
    dt, t0 = np.polyfit(n, t, 1)
    fit = t0 + n * dt
    step = float(d.max())
    if not dt > 0 or np.max(np.abs(fit - t)) > 0.5 * step * 1.01:
        return t, None
    note = (f"time column rounded to print precision ({int(np.sum(d == 0))} repeated values, print step "
            f"{step:.3g} s); uniform axis fitted: t0 {t0!r} s, interval {dt!r} s")
    return fit, note


def read_rigol(path, text, **options) -> list[Shot]:
    """Rigol CSV exports (DS1000Z/DS2000/DS4000/MSO5000/DS1000E), five layouts.

    ``X,CH1,..,Start,Increment`` / ``Sequence,Volt,..,<start>,<increment>``: t = Start + X * Increment
    (X is the sample number, which need not start at 0).  ``X,CH1,..`` / ``Second,Volt,..`` (DS1000E):
    X is the time in s.  ``Time(s),CH1(V),..`` ('Save Screen'): explicit time column (a trailing
    ``t0 = -5e-07s, tInc = 4e-10s`` is kept, tInc checked against the column).
    ``CH1(V),..,t0 = -25s, tInc = 2e-06s,`` ('Save Memory'): values only, t = t0 + n * tInc.
    Time columns printed with too few digits are rebuilt by :func:`uniform_from_rounded` (noted in
    ``meta.header["time_axis"]``).  Channels are named ``CH1``.. with the unit given (``Volt``, ``Voltage``,
    ``(V)`` -> V).  The alternate-trigger layout (``X(CH1),CH1,X(CH2),CH2``, one time axis per channel) is
    refused.
    """
    lines = split_lines(text)
    if not lines:
        raise ShotReadError(path, "no header line", line=1)
    layout = rigol_layout(lines[0], lines[1] if len(lines) > 1 else None)
    names = [x.strip() for x in lines[0].split(",")]
    while names and not names[-1]:
        names.pop()
    header = {"layout": layout or "unknown"}
    if layout == "alternate":
        raise ShotReadError(path, f"header {lines[0][:60]!r} has a time column per channel (alternate-trigger "
                                  "export), not supported; expected one time axis shared by every channel "
                                  "(X,CH1,CH2,... or X,CH1,..,Start,Increment)", line=1)
    if layout == "memory":
        chans, units, t0, tinc = _rigol_fields(path, names)
        if t0 is None or tinc is None:
            raise ShotReadError(path, "header lacks 't0 = ...' or 'tInc = ...' (Rigol 'Save Memory' CSV)", line=1)
        if not tinc > 0:
            raise ShotReadError(path, f"tInc {tinc!r} s, expected a positive sample interval", line=1)
        if len(lines) < 2:
            raise ShotReadError(path, "no data lines", line=2)
        n_fields = max(lines[1].count(",") + 1, len(chans))
        data = parse_block(path, lines[1:], 2, n_fields, range(len(chans)), names=chans, named=len(chans))
        t = t0 + np.arange(data.shape[0]) * tinc
        vals = data
        header.update({"t0": repr(t0), "tInc": repr(tinc)})
    elif layout == "time-column":
        chans, units, t0, tinc = _rigol_fields(path, names, skip=1)
        if len(lines) < 2:
            raise ShotReadError(path, "no data lines", line=2)
        ncol = 1 + len(chans)
        n_fields = max(lines[1].count(",") + 1, ncol)
        data = parse_block(path, lines[1:], 2, n_fields, range(ncol), names=["Time"] + chans, named=ncol)
        t = data[:, 0] * time_factor(names[0][5:-1], path, 1)
        t, note = uniform_from_rounded(path, t, 2)
        if note:
            header["time_axis"] = note
        check_time(path, t, 2)
        if tinc is not None:
            check_interval(path, t, tinc, what="tInc", line=1)
            header.update({"t0": repr(t0), "tInc": repr(tinc)})
        vals = data[:, 1:]
    elif layout in ("start-increment", "x-second"):
        i_end = names.index("Start") if layout == "start-increment" else len(names)
        chans = names[1:i_end]
        second = [x.strip() for x in lines[1].split(",")]
        if layout == "start-increment":
            i_start, i_inc = names.index("Start"), names.index("Increment")
            if len(second) <= i_inc:
                raise ShotReadError(path, f"second line has {len(second)} fields, expected Start and Increment "
                                          f"values in fields {i_start + 1} and {i_inc + 1}", line=2)
            start = _num(path, "Start", second[i_start], 2)
            inc = _num(path, "Increment", second[i_inc], 2)
            if not inc > 0:
                raise ShotReadError(path, f"Increment {inc!r}, expected a positive sample interval", line=2)
            header.update({"Start": second[i_start], "Increment": second[i_inc]})
        if len(second) < len(chans) + 1:
            raise ShotReadError(path, f"units line has {len(second)} fields, expected {len(chans) + 1}", line=2)
        units = second[1:len(chans) + 1]
        header["X"] = second[0]
        if len(lines) < 3:
            raise ShotReadError(path, "no data lines", line=3)
        n_fields = max(lines[2].count(",") + 1, len(chans) + 1)
        data = parse_block(path, lines[2:], 3, n_fields, range(len(chans) + 1), names=["X"] + chans,
                           named=len(chans) + 1)
        if second[0].lower() == "sequence":
            t = start + data[:, 0] * inc
        else:
            t = data[:, 0] * time_factor(second[0], path, 2)
            t, note = uniform_from_rounded(path, t, 3)
            if note:
                header["time_axis"] = note
            if layout == "start-increment":
                check_interval(path, t, inc, what="Increment", line=2)
        check_time(path, t, 3)
        vals = data[:, 1:]
    else:
        raise ShotReadError(path, f"header {lines[0][:60]!r} is not a Rigol CSV layout; expected "
                                  "X,CH1,..,Start,Increment / X,CH1,.. with a Second,Volt line / Time(s),CH1(V),.. / "
                                  "CH1(V),..,t0 = ..., tInc = ...", line=1)
    if not chans or any(not c for c in chans):
        raise ShotReadError(path, f"header {lines[0][:60]!r} names no channel (expected CH1, ...)", line=1)
    ch, un = {}, {}
    for j, c in enumerate(chans):
        u, k = _volts(units[j])
        ch[c] = vals[:, j] * k
        un[c] = u
    return [Shot(t, ch, un, _meta(path, "rigol", header))]


# ---------------------------------------------------------------------------------------- Siglent
def is_siglent(lines) -> bool:
    """Whether the first lines are a Siglent SDS CSV (``Record Length,Analog:N`` or ``Source,CH1`` then
    ``Second,Volt``/``Second,Value``)."""
    for i, ln in enumerate(lines[:40]):
        f = [x.strip() for x in ln.split(",")]
        if f[0].lower() == "second" and len(f) >= 2 and f[1].lower() in ("volt", "value", "v"):
            return i > 0 and (lines[0].startswith("Record Length,Analog:") or
                              lines[i - 1].split(",")[0].strip() == "Source")
    return False


def read_siglent(path, text, **options) -> list[Shot]:
    """Siglent SDS CSV: optional key,value header (``Record Length,Analog:N``, ``Sample Interval,Analog:dt``,
    ``Vertical Units,CH1:V,CH2:V``, ``Vertical Scale,CH1: 0.05``), ``Source,CH1,CH2``, ``Second,Value,Value``,
    then time,value rows (``+`` signs accepted).

    Channels are named by the ``Source`` line, else by the ``CHn:`` prefixes of ``Vertical Units`` /
    ``Vertical Scale``.  Units from ``Vertical Units`` (``CH1:V``), else V.  The header's record length
    and interval are kept in ``meta.header`` but not enforced: Siglent files are known to disagree with
    their own ``Record Length``; the time column is checked to increase.
    """
    lines = split_lines(text)
    header, where = {}, {}
    h = None
    for i, ln in enumerate(lines):
        f = [x.strip() for x in ln.split(",")]
        if f[0].lower() == "second":
            h = i
            break
        if f[0]:
            header[f[0]] = ",".join(x for x in f[1:] if x)
            where[f[0]] = i + 1
    if h is None:
        raise ShotReadError(path, "no 'Second,Volt' (or 'Second,Value') column header line (Siglent CSV)")
    cols = [x.strip() for x in lines[h].split(",")]
    while cols and not cols[-1]:
        cols.pop()
    n_ch = len(cols) - 1
    if n_ch < 1:
        raise ShotReadError(path, f"column header {lines[h]!r}, expected Second and one Volt/Value per channel",
                            line=h + 1)

    def prefixed(key):
        out = {}
        for item in header.get(key, "").split(","):
            if ":" in item:
                c, v = item.split(":", 1)
                if c.strip() and c.strip() != "Analog":
                    out[c.strip()] = v.strip()
        return out

    if "Source" in header:
        names = [x for x in header["Source"].split(",") if x]
    else:
        names = list(prefixed("Vertical Units")) or list(prefixed("Vertical Scale"))
    if not names and n_ch == 1:
        names = ["CH1"]
    if len(names) != n_ch:
        raise ShotReadError(path, f"{n_ch} value columns but the header names {len(names)} channels ({names}); "
                                  "expected a Source line naming each column", line=where.get("Source", h + 1))
    vunits = prefixed("Vertical Units")
    n_fields = max(lines[h + 1].count(",") + 1 if h + 1 < len(lines) else 0, len(cols))
    data = parse_block(path, lines[h + 1:], h + 2, n_fields, range(len(cols)), names=["Second"] + names,
                       named=len(cols))
    t = data[:, 0].copy()
    check_time(path, t, h + 2)
    ch, un = {}, {}
    for j, c in enumerate(names, start=1):
        u, k = _volts(vunits.get(c, cols[j] if cols[j].lower() == "volt" else "V"))
        ch[c] = data[:, j] * k
        un[c] = u
    return [Shot(t, ch, un, _meta(path, "siglent", header))]


# ---------------------------------------------------------------------------------------- PicoScope
def _sniff_sep(line: str) -> str:
    for s in ("\t", ";"):
        if s in line:
            return s
    return ","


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
    decimal = "," if sep != "," and "," in lines[first] else "."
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


# ---------------------------------------------------------------------------------------- LeCroy
def read_lecroy(path, text, **options) -> list[Shot]:
    """LeCroy CSV waveform: instrument line, ``Segments,N,SegmentSize,M``, segment table, ``Time,Ampl``, data.

    A sequence (segmented) acquisition gives one record per segment; each segment's time column is
    read as written (time relative to its own trigger).  The amplitude unit is not stated by the
    format; V is assumed.
    """
    lines = split_lines(text)
    header = {"instrument": lines[0].strip()}
    kind = [x.strip() for x in lines[0].split(",")]
    if len(kind) >= 3 and kind[2] and kind[2].lower() != "waveform":
        raise ShotReadError(path, f"LeCroy {kind[2]} export ({lines[0].strip()[:60]!r}), not a waveform; expected "
                                  "the third field of the first line to be 'Waveform'", line=1)
    f = [x.strip() for x in lines[1].split(",")] if len(lines) > 1 else []
    if len(f) < 4 or f[0] != "Segments" or f[2] != "SegmentSize":
        raise ShotReadError(path, f"line {lines[1][:60]!r}, expected 'Segments,N,SegmentSize,M'" if len(lines) > 1
                            else "expected a 'Segments,N,SegmentSize,M' line", line=2)
    n_seg = _num(path, "Segments", f[1], 2)
    size = _num(path, "SegmentSize", f[3], 2)
    if n_seg != int(n_seg) or n_seg < 1 or size != int(size) or size < 1:
        raise ShotReadError(path, f"Segments {f[1]!r}, SegmentSize {f[3]!r}: expected positive integers", line=2)
    n_seg, size = int(n_seg), int(size)
    hdr = None
    trig = []
    for i in range(2, len(lines)):
        c = [x.strip() for x in lines[i].split(",")]
        if c[0] == "Time":
            hdr = i
            break
        if c[0].startswith("#"):
            trig.append(lines[i].strip())
        elif i > 2:
            raise ShotReadError(path, f"line {lines[i][:60]!r}, expected a segment line '#k,...' or the column "
                                      "header 'Time,Ampl'", line=i + 1)
    if hdr is None:
        raise ShotReadError(path, "no 'Time,Ampl' column header line", line=len(lines))
    names = [x.strip() for x in lines[hdr].split(",") if x.strip()]
    if len(names) < 2:
        raise ShotReadError(path, f"column header {lines[hdr]!r}, expected Time,Ampl", line=hdr + 1)
    n_fields = max(lines[hdr + 1].count(",") + 1 if hdr + 1 < len(lines) else 2, len(names))
    data = parse_block(path, lines[hdr + 1:], hdr + 2, n_fields, range(len(names)), names=names, named=len(names))
    if data.shape[0] != n_seg * size:
        raise ShotReadError(path, f"{data.shape[0]} data rows, expected Segments x SegmentSize = {n_seg} x {size} "
                                  f"= {n_seg * size} (truncated file?)", line=2)
    if len(trig) != n_seg:
        raise ShotReadError(path, f"{len(trig)} segment lines (#k,...), expected {n_seg}", line=4)
    shots = []
    for k in range(n_seg):
        seg = data[k * size:(k + 1) * size]
        t = seg[:, 0].copy()
        check_time(path, t, hdr + 2 + k * size)
        h = dict(header, segment=trig[k])
        chans = {c: seg[:, j].copy() for j, c in enumerate(names[1:], start=1)}
        shots.append(Shot(t, chans, {c: "V" for c in chans}, _meta(path, "lecroy", h, k + 1, n_seg)))
    return shots


# ---------------------------------------------------------------------------------------- generic CSV
_TIME_NAMES = ("time", "t", "time_s", "x-axis", "x")
_UNIT_RE = re.compile(r"^(.*?)\s*(?:\((?P<p>[^)]*)\)|\[(?P<b>[^\]]*)\])\s*$")


def _split_unit(name: str):
    m = _UNIT_RE.match(name)
    if m:
        return m.group(1).strip(), (m.group("p") if m.group("p") is not None else m.group("b")).strip()
    for suf in ("_s", "_ms", "_us", "_ns"):
        if name.lower().endswith(suf) and name.lower().startswith(("time", "t_")):
            return name, suf[1:]
    if name.endswith("_V"):
        return name, "V"
    if name.endswith("_mV"):
        return name, "mV"
    return name, None


def read_generic(path, text, *, columns=None, **options) -> list[Shot]:
    """Generic delimited text: one header row of names, then numbers (``,``, ``;`` or tab separated).

    Parameters
    ----------
    columns : dict of str to str, optional
        ``{name in the Shot: column header in the file}``; the key ``"time"`` picks the time column,
        e.g. ``{"time": "t", "CH1": "ldv"}`` reads file column ``t`` as the time and file column
        ``ldv`` as channel ``CH1``.  When given, only the mapped channels are read.  Without it the
        time column is the one named ``time``/``t``/``time_s`` (any case, optional unit suffix) and
        every other column is a channel named by its header.

    Notes
    -----
    Units come from a ``(unit)`` / ``[unit]`` suffix or a ``_s``/``_ms``/``_V``/``_mV`` suffix of the
    header; time without a stated unit is in seconds, channels without one in volts.
    """
    lines = split_lines(text)
    sep = _sniff_sep(lines[0])
    names = [x.strip().strip('"') for x in lines[0].split(sep)]
    while names and not names[-1]:
        names.pop()
    if len(lines) < 2:
        raise ShotReadError(path, "no data lines after the header row", line=2)
    decimal = "," if sep != "," and "," in lines[1] else "."
    if columns:
        missing = [v for v in columns.values() if v not in names]
        if missing:
            raise ShotReadError(path, f"columns {missing} not in the header row; columns are {names}", line=1)
        if "time" not in columns:
            raise ShotReadError(path, f"columns= must map 'time' to the time column; columns are {names}", line=1)
        i_time = names.index(columns["time"])
        picks = [(k, names.index(v)) for k, v in columns.items() if k != "time"]
    else:
        i_time = None
        for j, n in enumerate(names):
            if _split_unit(n)[0].lower() in _TIME_NAMES or n.lower() in _TIME_NAMES:
                i_time = j
                break
        if i_time is None:
            raise ShotReadError(path, f"no time column (named time, t or time_s) among {names}; "
                                      "give columns={'time': ...}", line=1)
        picks = [(n, j) for j, n in enumerate(names) if j != i_time]
    if not picks:
        raise ShotReadError(path, f"no channel columns besides the time column; columns are {names}", line=1)
    n_fields = max(lines[1].count(sep) + 1, len(names))
    use = [i_time] + [j for _, j in picks]
    data = parse_block(path, lines[1:], 2, n_fields, sorted(set(use)), sep=sep, decimal=decimal, named=len(names))
    col = {j: data[:, i] for i, j in enumerate(sorted(set(use)))}
    tunit = _split_unit(names[i_time])[1] or "s"
    t = col[i_time] * time_factor(tunit, path, 1)
    check_time(path, t, 2, column=i_time + 1)
    ch, un = {}, {}
    for name, j in picks:
        u, k = _volts(_split_unit(names[j])[1] or "V")
        ch[name] = col[j] * k
        un[name] = u
    return [Shot(t, ch, un, _meta(path, "generic-csv", {"columns": sep.join(names)}))]


# ---------------------------------------------------------------------------------------- LabVIEW LVM
_EOH = "***End_of_Header***"


def read_lvm(path, text, **options) -> list[Shot]:
    """NI LabVIEW measurement file (.lvm): file header, then one or more segments (one record each).

    ``X_Columns No``: there is no time column and t = X0 + n * Delta_X.  ``X_Columns One``: the
    first column is the time (checked against Delta_X only when a write held more than one sample,
    ``Samples`` > 1; LabVIEW writes ``Delta_X 1`` for one-sample writes).  The trailing ``Comment``
    column is kept per row in ``meta.header["comments"]``.  ``Decimal_Separator`` and ``Separator``
    are honoured.
    """
    lines = text.splitlines()
    if not lines or not lines[0].startswith("LabVIEW Measurement"):
        raise ShotReadError(path, "first line is not 'LabVIEW Measurement'", line=1)
    sep = "\t"
    fh = {}
    i = 1
    while i < len(lines) and not lines[i].startswith(_EOH):
        f = lines[i].split("\t")
        if f[0].strip():
            fh[f[0].strip()] = f[1].strip() if len(f) > 1 else ""
        i += 1
    if i >= len(lines):
        raise ShotReadError(path, f"no {_EOH} line closing the file header", line=len(lines))
    if fh.get("Separator", "Tab") == "Comma":
        sep = ","
    decimal = fh.get("Decimal_Separator", ".") or "."
    xcols = fh.get("X_Columns", "One")
    if xcols not in ("No", "One", "Multi"):
        raise ShotReadError(path, f"X_Columns {xcols!r} not supported, expected 'No', 'One' or 'Multi'",
                            line=next((k + 1 for k, ln in enumerate(lines) if ln.startswith("X_Columns")), None))
    width = 2 if xcols == "Multi" else 1        # fields per channel: (X_Value, value) or value
    i += 1
    shots_raw = []
    while i < len(lines):
        if not lines[i].strip(sep + " "):
            i += 1
            continue
        seg_start = i
        sh = {}
        where = {}
        while i < len(lines) and not lines[i].startswith(_EOH):
            f = lines[i].split(sep)
            if f[0].strip():
                sh[f[0].strip()] = [x.strip() for x in f[1:]]
                where[f[0].strip()] = i + 1
            i += 1
        if i >= len(lines):
            raise ShotReadError(path, f"segment header from line {seg_start + 1} has no {_EOH} line", line=len(lines))
        i += 1
        if i >= len(lines):
            raise ShotReadError(path, "segment has no column-name line", line=i + 1)
        names = [x.strip() for x in lines[i].split(sep)]
        names_line = i + 1
        try:
            nch = int(sh["Channels"][0])
        except (KeyError, IndexError, ValueError):
            raise ShotReadError(path, "segment header lacks a valid 'Channels' count", line=seg_start + 1) from None
        chans = names[1:width * nch:width] if xcols == "Multi" else names[1:1 + nch]
        if len(chans) != nch or any(not c for c in chans) or \
                (xcols == "Multi" and any(x != "X_Value" for x in names[0:width * nch:width])):
            want = "X_Value and a channel name per channel" if xcols == "Multi" else f"X_Value and {nch} channel names"
            raise ShotReadError(path, f"column names {names}, expected {want}", line=names_line)
        i += 1
        first = i
        while i < len(lines) and lines[i].strip(sep + " ") and not lines[i].startswith("Channels"):
            i += 1
        body = lines[first:i]
        ncore = (width * nch) if xcols == "Multi" else 1 + nch
        core = []
        comments = []
        for ln in body:
            f = ln.split(sep)
            core.append(sep.join(f[:ncore]))
            comments.append(sep.join(f[ncore:]).strip())
        shots_raw.append((sh, where, chans, first, core, comments, seg_start))
    if not shots_raw:
        raise ShotReadError(path, "no data segment after the file header", line=len(lines))
    if lines and lines[-1].strip() and not text.endswith(("\n", "\r")):
        raise ShotReadError(path, "last line has no line end: the file looks truncated", line=len(lines))
    shots = []
    n = len(shots_raw)
    for k, (sh, where, chans, first, core, comments, seg_start) in enumerate(shots_raw, start=1):
        nch = len(chans)

        def per_channel(key, conv, required=True):
            """One value per channel (Multi layouts leave an empty field after each), or one for all."""
            vals = sh.get(key)
            if vals is None:
                if not required:
                    return None
                raise ShotReadError(path, f"segment header lacks {key}", line=seg_start + 1)
            vals = vals[0:width * nch:width] if xcols == "Multi" else vals[:nch]
            while vals and vals[-1] == "":
                vals.pop()
            if len(vals) not in (1, nch):
                raise ShotReadError(path, f"{key} has {len(vals)} values, expected {nch}", line=where[key])
            vals = vals * nch if len(vals) == 1 else vals
            return [conv(key, v) for v in vals]

        def num(key, v):
            return _num(path, key, v, where.get(key), decimal)

        def count(key, v):
            try:
                return int(v)
            except ValueError:
                raise ShotReadError(path, f"{key} {v!r}, expected a sample count", line=where.get(key)) from None

        samples = per_channel("Samples", count, required=False) or [0] * nch
        keep = [j for j in range(nch) if samples[j] != 0 or all(s == 0 for s in samples)]
        empty = [chans[j] for j in range(nch) if j not in keep]
        ns = max(samples)
        kept = [chans[j] for j in keep]
        if xcols == "Multi":
            use = [c for j in keep for c in (2 * j, 2 * j + 1)]
            cols = [x for c in kept for x in ("X_Value", c)]
            nf = 2 * nch
        else:
            use = ([0] if xcols == "One" else []) + [1 + j for j in keep]
            cols = (["X_Value"] if xcols == "One" else []) + kept
            nf = 1 + nch
        data = parse_block(path, core, first + 1, nf, use, sep=sep, decimal=decimal, names=cols)
        dx = [v for j, v in enumerate(per_channel("Delta_X", num)) if j in keep]
        x0 = [v for j, v in enumerate(per_channel("X0", num)) if j in keep]
        if len(set(dx)) > 1 or len(set(x0)) > 1:
            raise ShotReadError(path, f"channels have different X0 {x0} or Delta_X {dx}; expected one time axis",
                                line=where["Delta_X"])
        if data.shape[0] < ns:
            raise ShotReadError(path, f"segment has {data.shape[0]} data rows, its header says Samples {ns} "
                                      "(truncated file?)", line=where.get("Samples"))
        if xcols == "Multi":
            t = data[:, 0].copy()
            for m in range(1, len(keep)):
                other = data[:, 2 * m]
                bad = np.flatnonzero(other != t)
                if bad.size:
                    r = int(bad[0])
                    raise ShotReadError(path, f"X_Value of channel {kept[m]!r} is {other[r]!r}, that of "
                                              f"{kept[0]!r} {t[r]!r}; expected one time axis for every channel",
                                        line=first + 1 + r, column=2 * keep[m] + 1)
            if ns > 1:
                check_interval(path, t, dx[0], what="Delta_X", line=where["Delta_X"])
            vals = data[:, 1::2]
        elif xcols == "One":
            t = data[:, 0].copy()
            if ns > 1:
                check_interval(path, t, dx[0], what="Delta_X", line=where["Delta_X"])
            vals = data[:, 1:]
        else:
            if not dx[0] > 0:
                raise ShotReadError(path, f"Delta_X {dx[0]!r}, expected a positive interval", line=where["Delta_X"])
            t = x0[0] + np.arange(data.shape[0]) * dx[0]
            vals = data
        check_time(path, t, first + 1)
        units = per_channel("Y_Unit_Label", lambda key, v: v, required=False) or [""] * nch
        un = {c: units[j] for j, c in zip(keep, kept)}
        header = dict(fh)
        header.update({key: sep.join(v) for key, v in sh.items()})
        if any(comments):
            header["comments"] = comments
        if empty:
            header["empty_channels"] = empty
        shots.append(Shot(t, {c: vals[:, m].copy() for m, c in enumerate(kept)}, un,
                          _meta(path, "labview-lvm", header, k, n)))
    return shots


# ---------------------------------------------------------------------------------------- TDMS
_TDMS_TIME_NAMES = ("time", "time_s", "t", "zeit", "time (s)")

def read_tdms(path, raw: bytes, **options) -> list[Shot]:
    """NI TDMS file (needs the optional ``npTDMS`` package): one record per group with channels.

    Every channel of a group must share length, ``wf_increment`` and ``wf_start_offset``;
    t = wf_start_offset + n * wf_increment.  A group without waveform timing may instead hold a time
    channel (named ``Time``, ``time_s``, ``t`` or ``Zeit``; seconds unless its ``unit_string`` says
    otherwise), which then is the time axis.  Units from ``unit_string`` (V when absent).
    """
    try:
        from nptdms import TdmsFile
    except ImportError as e:
        raise ShotReadError(path, "reading TDMS needs the optional npTDMS package "
                                  "(pip install 'ldvkit[tdms]')") from e
    try:
        f = TdmsFile.read(io.BytesIO(raw))
    except Exception as e:      # npTDMS raises assorted errors on damaged files
        raise ShotReadError(path, f"not a readable TDMS file ({type(e).__name__}: {e})") from e
    groups = [g for g in f.groups() if len(g.channels())]
    if not groups:
        raise ShotReadError(path, "TDMS file holds no group with channels")
    shots = []
    for k, g in enumerate(groups, start=1):
        chans, units = {}, {}
        n = dt = t0 = None
        t = None
        clist = list(g.channels())
        if not any("wf_increment" in c.properties for c in clist):
            tc = next((c for c in clist if c.name.strip().lower() in _TDMS_TIME_NAMES), None)
            if tc is None:
                raise ShotReadError(path, f"group {g.name!r} channel {clist[0].name!r} has no wf_increment property "
                                          "and the group has no time channel (expected waveform timing, or a "
                                          f"channel named one of {', '.join(_TDMS_TIME_NAMES)})")
            tf = time_factor(str(tc.properties.get("unit_string", "s")) or "s", path)
            t = np.asarray(tc[:], dtype=np.float64) * tf
            if not np.all(np.isfinite(t)) or (t.size > 1 and not np.all(np.diff(t) > 0)):
                raise ShotReadError(path, f"group {g.name!r} time channel {tc.name!r} is not finite and strictly "
                                          "increasing, expected a time axis")
            n = t.size
            clist = [c for c in clist if c is not tc]
        for c in clist:
            p = c.properties
            a = np.asarray(c[:], dtype=np.float64)
            if t is not None:
                if a.size != n:
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has {a.size} samples, expected "
                                              f"{n} like the time channel")
            else:
                if "wf_increment" not in p:
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has no wf_increment property "
                                              "(expected waveform timing like the other channels)")
                c_dt, c_t0 = float(p["wf_increment"]), float(p.get("wf_start_offset", 0.0))
                if n is None:
                    n, dt, t0 = a.size, c_dt, c_t0
                elif (a.size, c_dt, c_t0) != (n, dt, t0):
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has {a.size} samples, "
                                              f"wf_increment {c_dt!r}, wf_start_offset {c_t0!r}; expected {n}, "
                                              f"{dt!r}, {t0!r} like the first channel")
            if np.isnan(a).any():
                raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has NaN at sample "
                                          f"{int(np.argmax(np.isnan(a)))}, expected numbers")
            big = np.abs(a) >= OVER_RANGE
            a[big] = np.copysign(np.inf, a[big])
            chans[c.name] = a
            units[c.name] = str(p.get("unit_string", "V")) or "V"
        if not chans:
            raise ShotReadError(path, f"group {g.name!r} holds only its time channel, expected data channels too")
        if t is None:
            if not dt > 0:
                raise ShotReadError(path, f"group {g.name!r}: wf_increment {dt!r}, expected a positive interval")
            t = t0 + np.arange(n) * dt
        header = {"group": g.name, **{f"{g.name}/{key}": str(v) for key, v in g.properties.items()}}
        meta = _meta(path, "tdms", header, k, len(groups))
        shots.append(Shot(t, chans, units, meta))
    return shots
