"""Keysight/Agilent CSV exports (InfiniiVision, Infiniium): detection, reader, writer."""
from __future__ import annotations

import re
import struct

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block, parse_number, split_lines
from ._binary import make_shot, quiet, real_file, uniform_time
from ._util import _meta, _num, ordered_channels, _rows, time_factor, _unit_word, _values, _volts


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


def detect(lines) -> bool:
    """InfiniiVision (``x-axis,...``) or Infiniium 'header on' CSV."""
    first = lines[0].strip() if lines else ""
    return first.lower().startswith("x-axis,") or is_infiniium(lines)


# ---------------------------------------------------------------------------------------- writer
def format_keysight(shot: Shot) -> str:
    """Keysight InfiniiVision CSV text of `shot`."""
    names = ordered_channels(shot)
    out = "x-axis," + ",".join(str(i + 1) for i in range(len(names))) + "\n"
    out += "second," + ",".join(_unit_word(shot.units[n]) for n in names) + "\n"
    cols = [_values(shot.time, "9.9E37")] + [_values(shot.channels[n], "9.9E37") for n in names]
    return out + _rows(cols)


# ---------------------------------------------------------------------------------------- Keysight .bin (binary)
def sniff_bin(raw: bytes, path) -> bool:
    """Keysight/Agilent ``.bin``: cookie ``AG`` and version ``01``, ``03`` or ``10``."""
    return raw[:2] == b"AG" and raw[2:4] in (b"01", b"03", b"10")


_AG_UNITS = {0: "", 1: "V", 2: "s", 3: "", 4: "A", 5: "dB", 6: "Hz"}


def _agxx_waves(f) -> tuple[int, list[dict]]:
    """The declared waveform count and each waveform record's header fields and buffers, from the parsed file."""
    n_declared = int(f.file_header.n_waveforms)
    waves = []
    for wv in f.waveforms:
        h = wv.wfm_header
        bufs = [(b.data_header.buffer_type, int(b.data_header.bytes_per_point), bytes(b.data_raw))
                for b in wv.buffers]
        waves.append(dict(label=str(h.waveform_label).strip(), wtype=int(h.waveform_type), n_pts=int(h.n_pts),
                          x_origin=float(h.x_origin), x_increment=float(h.x_increment),
                          y_units=int(getattr(h.y_units, "value", h.y_units)),
                          x_units=int(getattr(h.x_units, "value", h.x_units)),
                          segment=int(h.segment_index), time_tag=float(h.time_tag),
                          frame=str(h.frame_string).strip(), bufs=bufs))
    return n_declared, waves


def read_bin(src, **options) -> list[Shot]:
    """Keysight/Agilent binary waveform (``.bin``, AG01/AG03/AG10 headers), parsed by RigolWFM's AGxx parser.

    Each waveform record of the file is one channel, named by its label (``1``..``4`` as in the CSV
    exports; a math or memory label is kept as written); t = x_origin + k x_increment.  A segmented
    capture (records with a segment index) is one record per segment, each holding the channels of that
    segment, with the segment's time tag in ``meta.header["time_tag_s"]``.  Logic (digital) records are left
    out (listed in ``meta.header["logic_records_not_read"]``); a file of only logic records, peak-detect
    (min/max buffers) and histogram records are refused.
    """
    from RigolWFM import agilent_agxx_bin as _ag  # lazy: RigolWFM loads matplotlib (~0.6 s)

    path = src.path
    A = _ag.AgilentAgxxBin
    with real_file(src) as fname, quiet(path, "reading the Keysight waveform (RigolWFM AGxx parser)") as notes:
        f = A.from_file(fname)
        try:
            n_declared, waves = _agxx_waves(f)
        finally:
            f.close()                       # kaitaistruct's from_file leaves its file open
    if len(waves) != n_declared:
        raise ShotReadError(path, f"file header declares {n_declared} waveform records, {len(waves)} found "
                                  "(truncated file?)")
    logic, groups = [], {}
    for i, w in enumerate(waves, start=1):
        where = f"waveform record {i} ({w['label'] or 'no label'})"
        types = [b[0] for b in w["bufs"]]
        if w["wtype"] == A.WaveformTypeEnum.logic or all(t in (A.BufferTypeEnum.logic_u8, A.BufferTypeEnum.digital_u8)
                                                         for t in types):
            logic.append(w["label"])
            continue
        if w["wtype"] == A.WaveformTypeEnum.peak_detect or A.BufferTypeEnum.maximum_float32 in types or \
                A.BufferTypeEnum.minimum_float32 in types:
            raise ShotReadError(path, f"{where} is a peak-detect record (min/max buffers), not sampled values; "
                                      "save in normal, high-resolution or average acquisition mode")
        if w["wtype"] in (A.WaveformTypeEnum.horizontal_histogram, A.WaveformTypeEnum.vertical_histogram) or \
                A.BufferTypeEnum.counts_i32 in types:
            raise ShotReadError(path, f"{where} is a histogram, not a waveform")
        if len(w["bufs"]) != 1 or types[0] != A.BufferTypeEnum.normal_float32 or w["bufs"][0][1] != 4:
            raise ShotReadError(path, f"{where}: buffers {[(int(t), b) for t, b, _ in w['bufs']]} (type, bytes per "
                                      "point); expected one float32 buffer")
        if w["x_units"] not in (0, 2):
            raise ShotReadError(path, f"{where}: x unit code {w['x_units']}, expected seconds (a time record)")
        buf = w["bufs"][0][2]
        if len(buf) % 4:
            raise ShotReadError(path, f"{where}: float32 buffer of {len(buf)} bytes, not a whole number of samples "
                                      "(damaged file?)")
        data = np.frombuffer(buf, dtype="<f4").astype(np.float64)
        if data.size != w["n_pts"]:
            raise ShotReadError(path, f"{where}: header says {w['n_pts']} points, the buffer holds {data.size} "
                                      "(truncated file?)")
        groups.setdefault(w["segment"], []).append((w, data))
    if not groups:
        raise ShotReadError(path, f"file holds only logic (digital) records ({', '.join(logic) or 'unlabelled'}), "
                                  "no analog channel")
    keys = sorted(groups)
    shots = []
    for k, seg in enumerate(keys, start=1):
        channels, units = {}, {}
        w0 = groups[seg][0][0]
        for w, data in groups[seg]:
            name = w["label"] or str(len(channels) + 1)
            if name.startswith("Channel "):
                name = name[len("Channel "):].strip()       # as the Infiniium CSV reader names it
            if name in channels:
                raise ShotReadError(path, f"segment {seg}: channel label {name!r} appears twice")
            if (w["n_pts"], w["x_origin"], w["x_increment"]) != (w0["n_pts"], w0["x_origin"], w0["x_increment"]):
                raise ShotReadError(path, f"channel {name!r}: {w['n_pts']} points from {w['x_origin']!r} s every "
                                          f"{w['x_increment']!r} s, channel {w0['label']!r} {w0['n_pts']} from "
                                          f"{w0['x_origin']!r} s every {w0['x_increment']!r} s; expected one time axis")
            channels[name] = data
            units[name] = _AG_UNITS.get(w["y_units"], "")
        header = {"frame": w0["frame"], "x_origin": repr(w0["x_origin"]), "x_increment": repr(w0["x_increment"]),
                  "labels": ",".join(channels)}
        if len(keys) > 1 or seg:
            header.update(segment=seg, time_tag_s=w0["time_tag"])
        if logic:
            header["logic_records_not_read"] = logic
        if notes:
            header["library_notes"] = list(notes)
        t = uniform_time(path, w0["n_pts"], w0["x_origin"], w0["x_increment"], f"segment {seg}" if seg else "record")
        shots.append(make_shot(path, "keysight-bin", t, channels, units, header, k, len(keys)))
    return shots


# ---------------------------------------------------------------------------------------- Keysight .bin (writer)
def keysight_bin_bytes(records, *, version: str = "10", n_declared: int | None = None, date: str = "15 DEC 2026",
                       time: str = "06:00:00:00", frame: str = "DSO-X 1102G:CN00000000") -> bytes:
    """The bytes of a Keysight/Agilent ``.bin`` holding `records` (the layout :func:`read_bin` reads).

    Parameters
    ----------
    records : list of dict
        One per waveform record: ``label``, ``data`` (values, written as float32), ``x_origin`` [s],
        ``x_increment`` [s] and optionally ``segment`` (0), ``time_tag`` (0.0 s), ``waveform_type`` (1 normal,
        2 peak detect, 6 logic), ``y_units`` (1 V), ``x_units`` (2 s), ``n_pts`` (the data's length) and
        ``buffers`` (list of (buffer_type, bytes_per_point, bytes)) to override the one float32 buffer.
    version : str
        File version after the ``AG`` cookie (``"01"``, ``"03"``, ``"10"``).
    n_declared : int, optional
        Waveform count written in the file header (default: ``len(records)``).
    date, time, frame : str
        The header's date, time and frame (model:serial) strings.

    Notes
    -----
    Layout: file header ``AG10`` + u4 file size + u4 n_waveforms; per waveform a 140-byte header (u4 size,
    u4 type, u4 n_buffers, u4 n_pts, u4 count, f4 x_display_range, f8 x_display_origin, f8 x_increment,
    f8 x_origin, u4 x_units, u4 y_units, 16s date, 16s time, 24s frame, 16s label, f8 time_tag,
    u4 segment_index), then per buffer a 12-byte header (u4 size, u2 buffer_type, u2 bytes_per_point,
    u4 buffer_size) and the data.
    """
    body = b""
    for r in records:
        data = np.asarray(r.get("data", []), dtype="<f4")
        bufs = r.get("buffers") or [(1, 4, data.tobytes())]
        n_pts = int(r.get("n_pts", data.size))
        hdr = struct.pack("<IIIIIfddd II16s16s24s16sdI", 140, int(r.get("waveform_type", 1)), len(bufs), n_pts, 1,
                          float(n_pts * r["x_increment"]), float(r["x_origin"]), float(r["x_increment"]),
                          float(r["x_origin"]), int(r.get("x_units", 2)), int(r.get("y_units", 1)),
                          date.encode(), time.encode(), frame.encode(), str(r["label"]).encode(),
                          float(r.get("time_tag", 0.0)), int(r.get("segment", 0)))
        body += hdr
        for btype, bpp, raw in bufs:
            body += struct.pack("<IHHI", 12, btype, bpp, len(raw)) + raw
    n = len(records) if n_declared is None else n_declared
    return b"AG" + version.encode() + struct.pack("<II", 12 + len(body), n) + body


def format_keysight_bin(shot: Shot) -> bytes:
    """A Keysight/Agilent ``.bin`` of `shot`: one float32 waveform record per channel, labelled ``1``, ``2``, ..
    (LDV first, trigger second), x_origin = the first sample's time, x_increment = the mean sample interval.

    float32 keeps ~7 significant digits of each value (an ADC code of a 12-bit record is kept exactly);
    +-inf (over-range) is written as +-inf.  Raises ValueError for NaN samples or an uneven time axis.
    """
    names = ordered_channels(shot)
    dt = _even_interval(shot)
    units = {u: k for k, u in _AG_UNITS.items() if u}
    recs = []
    for i, n in enumerate(names):
        y = np.asarray(shot.channels[n], dtype=np.float64)
        if np.isnan(y).any():
            raise ValueError(f"channel {n}: NaN at sample {int(np.argmax(np.isnan(y)))}; instrument files hold "
                             "numbers")
        recs.append(dict(label=str(i + 1), data=y, x_origin=float(shot.time[0]), x_increment=dt,
                         y_units=units.get(shot.units.get(n, ""), 0)))
    return keysight_bin_bytes(recs, date="", time="", frame="ldvkit")


def _even_interval(shot: Shot) -> float:
    """The sample interval of an evenly sampled shot (binary formats store t0 and dt, not a time column)."""
    t = np.asarray(shot.time, dtype=np.float64)
    if t.size < 2:
        raise ValueError("a binary waveform needs at least 2 samples")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(t - (t[0] + np.arange(t.size) * dt))) > 1e-6 * dt:
        raise ValueError("uneven time axis: binary waveform formats store a start and an interval only")
    return float(dt)
