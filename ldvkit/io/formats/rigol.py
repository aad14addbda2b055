"""Rigol CSV exports (DS1000E/Z, DS2000/4000, MSO5000; five layouts): detection and reader."""
from __future__ import annotations

import re

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block, split_lines
from ._binary import make_shot, quiet, real_file, suffix, uniform_time, unit_name
from ._util import _meta, _num, _seconds, time_factor, _volts


# ---------------------------------------------------------------------------------------- Rigol
_RIGOL_CHANNEL_RE = re.compile(r"^(CH\d+|MATH\d*|M\d+|D\d+|REF\d*|R\d+)\((?P<u>[^)]*)\)$")
_RIGOL_KEY_RE = re.compile(r'^\s*"[^"]*=\s*"\s*,')
_RIGOL_SPACED_RE = re.compile(r"^CH\s*(?P<n>\d+)\s*\((?P<u>[^)]*)\)$")    # DS1000D 'CH 1 (V)'
_RIGOL_MEMORY_RE = re.compile(r"^\s*(?P<k>t0|tInc)\s*=\s*(?P<v>\S+?)\s*$", re.IGNORECASE)


def rigol_layout(first: str, second: str | None) -> str | None:
    """Which Rigol CSV layout the first two lines show (None when none).

    ``"start-increment"`` (``X,CH1,..,Start,Increment``), ``"x-second"`` (DS1000E ``X,CH1`` / ``Second,Volt``),
    ``"alternate"`` (``X(CH1),CH1,X(CH2),CH2``), ``"x-unit"`` (DS1000D ``X,CH 1 (V),CH 2 (V)`` then data rows:
    the unit in each column's name, no second header line), ``"time-column"`` (``Time(s),CH1(V)``), ``"memory"``
    (``CH1(V),t0 = -25s, tInc = 2e-06s,``), ``"key-block"`` (DS1000E/D as the scope writes it:
    ``"Number of Data points =",8192,`` rows, then ``"Time (s)","Voltage (V)",..``).
    """
    if _RIGOL_KEY_RE.match(first):
        return "key-block"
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
    if (f[0] == "X" or (f[0] == "" and all(re.match(r"^CH\d+$", c) for c in f[1:]))) and len(f) >= 2 and sec \
            and sec[0] in ("second", "seconds", "s"):
        return "x-second"           # DS1000E 'X,CH1' and DS1000B/C ',CH1,CH2,CH3,CH4' over 'Second,Volt,..'
    if f[0] == "X" and len(f) >= 2 and all(_RIGOL_SPACED_RE.match(c) for c in f[1:]) and sec and _is_number(sec[0]):
        return "x-unit"             # DS1000D 'X,CH 1 (V),CH 2 (V)' then data rows

    rest = [c for c in f[1:] if not _RIGOL_MEMORY_RE.match(c)]
    if f[0].lower() in ("time(s)", "time(ms)", "time(us)", "time(ns)") and rest and \
            all(_RIGOL_CHANNEL_RE.match(c) for c in rest):
        return "time-column"
    if any(_RIGOL_MEMORY_RE.match(c) for c in f) and _RIGOL_CHANNEL_RE.match(f[0]) and \
            all(_RIGOL_CHANNEL_RE.match(c) for c in rest):
        return "memory"
    return None


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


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


def _unquote(cell: str) -> str:
    c = cell.strip()
    return c[1:-1].strip() if len(c) >= 2 and c[0] == c[-1] == '"' else c


def _read_key_block(path, lines) -> list[Shot]:
    """DS1000E/D CSV as the scope writes it (see :func:`read_rigol`)."""
    header, where, chan_row = {}, {}, None
    hdr = None
    for i, ln in enumerate(lines):
        f = [_unquote(x) for x in ln.split(",")]
        key = f[0].rstrip("=").strip()
        if f[0].lower().startswith("time") and not f[0].endswith("="):
            hdr = i         # "Time (s)" (a "Time Scale (s/DIV) =" key row ends with '=')
            break
        if key == "Channel Data":
            chan_row = [x for x in f[1:] if x]
            where[key] = i + 1
            continue
        if key:
            header[key] = ",".join(x for x in f[1:] if x)
            where[key] = i + 1
    if hdr is None:
        raise ShotReadError(path, "no '\"Time (s)\",\"Voltage (V)\",..' column header after the key rows "
                                  "(Rigol DS1000E/D CSV)", line=len(lines))
    cols = [_unquote(x) for x in lines[hdr].split(",")]
    while cols and not cols[-1]:
        cols.pop()
    n_ch = len(cols) - 1
    if n_ch < 1:
        raise ShotReadError(path, f"column header {lines[hdr]!r}, expected Time (s) and one Voltage (V) per channel",
                            line=hdr + 1)
    if chan_row is not None:
        names = [c.replace(" ", "") for c in chan_row]
        if len(names) != n_ch:
            raise ShotReadError(path, f"'Channel Data' names {len(names)} channels, the column header has {n_ch} "
                                      "value columns", line=where["Channel Data"])
    else:
        names = [f"CH{j}" for j in range(1, n_ch + 1)]
    body = lines[hdr + 1:]
    while body and not body[-1].replace(",", "").strip():
        body = body[:-1]            # the trailing ',,' row the scope writes
    if not body:
        raise ShotReadError(path, "no data rows after the column header", line=hdr + 2)
    n_fields = max(body[0].count(",") + 1, len(cols))
    data = parse_block(path, body, hdr + 2, n_fields, range(len(cols)), names=["Time"] + names, named=len(cols))
    tunit = re.search(r"\(([^)]*)\)", cols[0])
    t = data[:, 0] * time_factor(tunit.group(1) if tunit else "s", path, hdr + 1)
    t, note = uniform_from_rounded(path, t, hdr + 2)
    out_header = dict(header, layout="key-block")
    if note:
        out_header["time_axis"] = note
    check_time(path, t, hdr + 2)
    key_n = "Number of Data points"
    if key_n in header:
        n_decl = _num(path, key_n, header[key_n].split(",")[0], where[key_n])
        if n_decl != t.size:
            raise ShotReadError(path, f"{key_n} {header[key_n]} but {t.size} data rows (truncated file?)",
                                line=where[key_n])
    key_f = "Sampling Frequency (Hz)"
    if key_f in header:
        fs = _num(path, key_f, header[key_f].split(",")[0], where[key_f])
        if not fs > 0:
            raise ShotReadError(path, f"{key_f} {fs!r}, expected a positive rate", line=where[key_f])
        check_interval(path, t, 1.0 / fs, what="sampling interval (1 / Sampling Frequency)", line=where[key_f])
    units = [(re.search(r"\(([^)]*)\)", c) or [None, "V"])[1] for c in cols[1:]]
    ch, un = {}, {}
    for j, c in enumerate(names):
        u, k = _volts(units[j])
        ch[c] = data[:, j + 1] * k
        un[c] = u
    return [Shot(t, ch, un, _meta(path, "rigol", out_header))]


def read_rigol(path, text, **options) -> list[Shot]:
    """Rigol CSV exports (DS1000Z/DS2000/DS4000/MSO5000/DS1000E), five layouts.

    ``X,CH1,..,Start,Increment`` / ``Sequence,Volt,..,<start>,<increment>``: t = Start + X * Increment
    (X is the sample number, which need not start at 0).  ``X,CH1,..`` / ``Second,Volt,..`` (DS1000E):
    X is the time in s.  ``Time(s),CH1(V),..`` ('Save Screen'): explicit time column (a trailing
    ``t0 = -5e-07s, tInc = 4e-10s`` is kept, tInc checked against the column).
    ``CH1(V),..,t0 = -25s, tInc = 2e-06s,`` ('Save Memory'): values only, t = t0 + n * tInc.
    Time columns printed with too few digits are rebuilt by :func:`uniform_from_rounded` (noted in
    ``meta.header["time_axis"]``).  Channels are named ``CH1``.. with the unit given (``Volt``, ``Voltage``,
    ``(V)`` -> V).  ``X,CH 1 (V),CH 2 (V)`` (DS1000D, no second header line): X is the time in s,
    channels ``CH1``, ``CH2`` with the unit in the parentheses.  The alternate-trigger layout
    (``X(CH1),CH1,X(CH2),CH2``, one time axis per channel) is refused.
    """
    lines = split_lines(text)
    if not lines:
        raise ShotReadError(path, "no header line", line=1)
    layout = rigol_layout(lines[0], lines[1] if len(lines) > 1 else None)
    names = [x.strip() for x in lines[0].split(",")]
    while names and not names[-1]:
        names.pop()
    header = {"layout": layout or "unknown"}
    if layout == "key-block":
        return _read_key_block(path, lines)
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
    elif layout == "x-unit":
        fields = [_RIGOL_SPACED_RE.match(c) for c in names[1:]]
        chans = [f"CH{m.group('n')}" for m in fields]
        if len(set(chans)) < len(chans):
            raise ShotReadError(path, f"header {lines[0][:60]!r} names a channel twice; expected one column per "
                                      "channel", line=1)
        units = [m.group("u") or "V" for m in fields]
        ncol = 1 + len(chans)
        n_fields = max(lines[1].count(",") + 1, ncol)
        data = parse_block(path, lines[1:], 2, n_fields, range(ncol), names=["X"] + chans, named=ncol)
        t, note = uniform_from_rounded(path, data[:, 0], 2)
        if note:
            header["time_axis"] = note
        check_time(path, t, 2)
        vals = data[:, 1:]
        header["columns"] = names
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


def detect(lines) -> bool:
    """One of the Rigol CSV layouts (:func:`rigol_layout`)."""
    first = lines[0].strip() if lines else ""
    return rigol_layout(first, lines[1] if len(lines) > 1 else None) is not None


# ---------------------------------------------------------------------------------------- Rigol .wfm / .bin (binary)
_RIGOL_WFM_MAGIC = (b"\xa5\xa5\xa4\x01", b"\xa1\xa5\x00\x00", b"\x01\xff\xff\xff", b"\xa5\xa5\x38\x00",
                    b"\xa5\xa5\x00\x00")


def sniff_wfm(raw: bytes, path) -> bool:
    """Rigol ``.wfm`` signatures (DS1000B/C/D/E/Z, DS2000/4000/6000; DHO ``.wfm`` by its lead-in and name)."""
    return raw[:4] in _RIGOL_WFM_MAGIC or (raw[:4] == b"\x02\x00\x00\x00" and suffix(path) == ".wfm")


def sniff_bin(raw: bytes, path) -> bool:
    """Rigol ``.bin`` signatures (``RG01`` MSO5000/7000/8000, ``RG03`` DHO800/1000)."""
    return raw[:4] in (b"RG01", b"RG03")


def read_rigol_binary(src, fmt: str, **options) -> list[Shot]:
    """Rigol binary waveform (``.wfm`` or ``.bin``) through RigolWFM: one record, channels ``CH1``..``CH4``.

    t = t0 + k dt with dt the header's seconds per point and t0 the header's first-sample time (RigolWFM's
    time array is used for t0 only: its DS1000B/C/D/E arrays are spaced by a linspace, ~1e-4 off).  Every
    enabled analog channel must share the sample count and t0.  A file whose analog channels are all off
    (a logic-only capture, or RigolWFM's 'no channels' warning) is refused.
    """
    from RigolWFM import wfm as _wfm  # lazy: RigolWFM loads matplotlib (~0.6 s)

    path = src.path
    with real_file(src) as fname, quiet(path, "reading the Rigol waveform (RigolWFM)") as notes:
        w = _wfm.Wfm.from_file(fname)
    chans = [c for c in w.channels if c.volts is not None and len(c.volts)]
    if not chans:
        if w.logic_channels:
            raise ShotReadError(path, f"Rigol {w.header_name} file holds only logic (digital) channels "
                                      f"({', '.join(sorted(w.logic_channels))}), no analog channel; save the analog "
                                      "channels (CH1..CH4)")
        said = "; ".join(notes) or "no channel enabled"
        raise ShotReadError(path, f"Rigol {w.header_name} file holds no analog channel data (RigolWFM: {said})")
    channels, units, axes = {}, {}, []
    for c in chans:
        name = f"CH{c.channel_number}"
        dt = float(c.seconds_per_point)
        t0 = float(c.times[0]) if c.times is not None and len(c.times) else float("nan")
        axes.append((name, len(c.volts), t0, dt))
        channels[name] = c.volts
        units[name] = unit_name(c.unit) or "V"
    n, t0, dt = axes[0][1:]
    for a in axes[1:]:
        if a[1] != n or not np.isclose(a[2], t0, rtol=0, atol=1e-6 * dt) or not np.isclose(a[3], dt, rtol=1e-9):
            raise ShotReadError(path, f"channel {a[0]} has {a[1]} samples from {a[2]!r} s every {a[3]!r} s, "
                                      f"{axes[0][0]} {n} from {t0!r} s every {dt!r} s; expected one time axis")
    t = uniform_time(path, n, t0, dt)
    header = {"model": str(w.header_name), "parser": str(w.parser_name), "firmware": str(w.firmware),
              "serial_number": str(w.serial_number),
              **{f"{f'CH{c.channel_number}'}_{k}": str(getattr(c, k)) for c in chans
                 for k in ("coupling", "volt_per_division", "probe_value", "inverted")}}
    if w.logic_channels:
        header["logic_channels_not_read"] = sorted(w.logic_channels)
    if notes:
        header["library_notes"] = list(notes)
    return [make_shot(path, fmt, t, channels, units, header, 1, 1)]
