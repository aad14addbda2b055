"""Tektronix CSV exports (TDS/TBS one file per channel, 4/5/6-series MSO): detection, readers, writers."""
from __future__ import annotations

import io as _io
import re
from pathlib import Path

import numpy as np
from kaitaistruct import KaitaiStream

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block, split_lines
from ._binary import make_shot, quiet, real_file, uniform_time, unit_name
from ._util import _meta, _num, ordered_channels, _rows, time_factor, _values, _volts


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
    Channels keep the column's name (``REF7``); ``meta.header["channel_aliases"]`` gives the name the record's
    ``.wfm`` export is read with when it differs (from the column's label; ``CH1`` for an unlabelled ``REFn`` or
    ``MATHn`` column), which an experiment.toml may use instead (:func:`ldvkit.io.folder.read_folder`).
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
    # the name a .wfm of the same record gets (from its label; CH1 without one), when it is not the column's;
    # an unlabelled CHn column gets none (CHn is what a user means by that name)
    labels = next(([x.strip().strip('"') for x in ln.split(",")[1:]] for ln in lines[:hdr]
                   if ln.split(",")[0].strip() in ("Labels", "Label")), [])
    labels += [""] * (len(chans) - len(labels))
    aliases = {c: [_tek_channel(lb)] for c, lb in zip(chans, labels)
               if _tek_channel(lb) != c and (lb or not re.match(r"^CH\d+$", c))}
    if aliases:
        header["channel_aliases"] = aliases
    return _tek_records(path, "tektronix-mso", t, channels, units, header, where, record_length=one("Record Length"),
                        interval=one("Sample Interval"), frames=one("FastFrame Count"), first_line=hdr + 2)


def detect_tds(lines) -> bool:
    """TDS/TBS one-channel CSV: ``Record Length,...`` with data in columns 4-5 from line 1."""
    first = lines[0].strip() if lines else ""
    return first.lower().startswith("record length,") and first.count(",") >= 4 and \
        any(x.strip() for x in first.split(",")[3:5])   # a padded key,value row has none


def detect_mso(lines) -> bool:
    """4/5/6-series / MSO CSV: a ``TIME`` column header row and Tektronix header keys."""
    return any(ln.split(",")[0].strip().upper() == "TIME" for ln in lines) and \
        any(ln.split(",")[0].strip() in ("Record Length", "Sample Interval", "Model", "Zero Index") for ln in lines)


# ---------------------------------------------------------------------------------------- writers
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


# ---------------------------------------------------------------------------------------- Tektronix .wfm / .isf
_TEK_NAME_RE = re.compile(r"^\s*(CH|MATH|REF|M|R)\s*(\d+)\s*$", re.IGNORECASE)


#: What another export of the same record may call a channel whose file does not say its source: a ``.wfm``/``.isf``
#: whose label names no channel is read as ``CH1``, while the CSV of that record names it by its source (fnmatch
#: patterns, matched case-sensitively).
TEK_SOURCES = ("CH[1-8]", "REF[1-8]", "MATH[1-8]")


def _tek_aliases(label: str, name: str) -> dict:
    """``{name: [aliases]}`` for ``meta.header["channel_aliases"]`` of a one-channel Tek binary record."""
    return {name: list(TEK_SOURCES)} if _TEK_NAME_RE.match((label or "").split(",")[0].strip().strip('"')) is None \
        else {}


def _tek_channel(label: str, default: str = "CH1") -> str:
    """``CH1``, ``MATH1``, ``REF1`` from a label such as ``Ch1``/``Math 1``/``Ref1`` (its first comma field)."""
    m = _TEK_NAME_RE.match((label or "").split(",")[0].strip().strip('"'))
    if not m:
        return default
    kind = {"M": "MATH", "R": "REF"}.get(m.group(1).upper(), m.group(1).upper())
    return f"{kind}{int(m.group(2))}"


def sniff_wfm(raw: bytes, path) -> bool:
    """Tektronix ``.wfm``: byte-order word 0x0F0F/0xF0F0 then ``:WFM#00n``, or a legacy ``LLWFM`` file."""
    return (len(raw) > 8 and raw[0] in (0x0F, 0xF0) and raw[1] in (0x0F, 0xF0) and raw[3:7] == b"WFM#") or \
        b"LLWFM" in raw[:8]


def sniff_isf(raw: bytes, path) -> bool:
    """Tektronix ``.isf``: an ASCII ``WFMP``/``WFMO`` preamble and a ``:CURV`` block in the first 8 kB."""
    head = raw[:8192]
    return b":CURV" in head and (b"WFMP" in head.upper() or b"NR_P" in head.upper())


def _tek_tt_offsets(path, raw: bytes) -> list[float]:
    """Each frame's trigger-to-sample fraction (update spec ``tt_offset``, in samples) from RigolWFM's WFM parser.

    Tektronix's own CSV export puts sample k at ``dim_offset + (k + tt_offset) dim_scale``; the header's
    ``dim_offset`` alone (what RigolWFM and ldvkit use for t0) is that axis less a fraction of a sample.
    """
    from RigolWFM import tek as _tek  # lazy: RigolWFM loads matplotlib (~0.6 s)

    version = raw[3:10]
    if version not in (b"WFM#001", b"WFM#002", b"WFM#003"):
        return []
    le = raw[:2] == b"\x0f\x0f"
    if version == b"WFM#001":
        cls = _tek._TekWfm001Le if le else _tek._TekWfm001Be
    else:
        cls = _tek._TekWfm002Le if le else _tek._TekWfm002Be
    with quiet(path, "reading the Tektronix WFM header (RigolWFM)"):
        k = cls(KaitaiStream(_io.BytesIO(raw)))
        specs = [k.wfm_header.update_spec] + list(getattr(k, "frame_update_specs", None) or [])
        return [float(sp.tt_offset) for sp in specs]


def read_tek_wfm(src, **options) -> list[Shot]:
    """Tektronix binary waveform (WFM#001-003, legacy LLWFM) through RigolWFM.

    One record per FastFrame frame (``frame_count`` > 1), each on its own trigger's time axis
    (t = x_origin + k x_increment) with the frame's trigger time relative to frame 1 in
    ``meta.header["trigger_time_s"]``.  A .wfm holds one channel: named ``CH1``, or the channel its
    waveform label names (``CH2``, ``MATH1``, ``REF1``); the label is kept in ``meta.header["label"]``.
    A file whose label names no channel does not say its source: its ``CH1`` accepts any Tek source name
    (:data:`TEK_SOURCES`, in ``meta.header["channel_aliases"]``), the name its CSV export uses (``REF7``).
    t0 is the header's dim_offset (as RigolWFM reads it); the trigger's sub-sample position
    (``tt_offset``, which Tektronix's CSV export adds to every time) is kept in
    ``meta.header["tt_offset_samples"]``.  Digital (logic) and IQ records are refused.
    """
    from RigolWFM import tek as _tek  # lazy: RigolWFM loads matplotlib (~0.6 s)

    path = src.path
    raw = src.raw
    if raw[3:7] == b"WFM#" and len(raw) >= 15:
        order = "<" if raw[:2] == b"\x0f\x0f" else ">"
        to_eof = int(np.frombuffer(raw[11:15], dtype=f"{order}i4")[0])
        if len(raw) < 15 + to_eof:
            raise ShotReadError(path, f"Tektronix WFM header says {15 + to_eof} bytes, the file has {len(raw)} "
                                      "(truncated file?)")
    tt = _tek_tt_offsets(path, raw)
    shots = []
    with real_file(src) as fname:
        k, n_frames = 0, 1
        while k < n_frames:
            with quiet(path, "reading the Tektronix waveform (RigolWFM)") as notes:
                w = _tek.from_file(fname, frame=k)
            h = w.header
            if getattr(w, "logic_channels", None):
                raise ShotReadError(path, "Tektronix digital (logic) waveform, not an analog record; save an analog "
                                          "channel (CH1..CH4)")
            if getattr(w, "tekmeta", None) and any(key.startswith("IQ_") for key in w.tekmeta):
                raise ShotReadError(path, "Tektronix IQ (spectrum-view) record, not a time-domain voltage record")
            n_frames = int(getattr(h, "frame_count", 1) or 1)
            data = h.channel_data[0]
            if data is None or not len(data):
                raise ShotReadError(path, f"frame {k + 1}: no samples (truncated file?)")
            label = str(getattr(h, "trace_label", "") or "")
            name = _tek_channel(label)
            header = {"label": label, "model": str(h.model), "frame_count": n_frames,
                      "x_origin": repr(float(h.x_origin)), "x_increment": repr(float(h.x_increment))}
            aliases = _tek_aliases(label, name)
            if aliases:
                header["channel_aliases"] = aliases
            if k < len(tt):
                header["tt_offset_samples"] = tt[k]
            if n_frames > 1:
                header.update(frame=k + 1, trigger_time_s=float(h.frame_trigger_offset))
            if notes:
                header["library_notes"] = list(notes)
            t = uniform_time(path, len(data), h.x_origin, h.x_increment, f"frame {k + 1}")
            shots.append((t, {name: data}, {name: unit_name(h.ch[0].unit) or "V"}, header))
            k += 1
    n = len(shots)
    return [make_shot(path, "tektronix-wfm", t, c, u, hd, i + 1, n) for i, (t, c, u, hd) in enumerate(shots)]


def read_tek_isf(src, **options) -> list[Shot]:
    """Tektronix internal save format (``.isf``): ASCII preamble and binary curve, through RigolWFM.

    t = XZERO + (k - PT_OFF) XINCR; the channel is named from the WFID's first field (``Ch1`` -> ``CH1``),
    the WFID kept in ``meta.header["WFID"]``.  Envelope records (``PT_FMT ENV``: min/max pairs), ASCII-encoded
    curves, a time unit other than s and a curve shorter than NR_PT (a truncated file) are refused.
    """
    from RigolWFM import isf as _isf  # lazy: RigolWFM loads matplotlib (~0.6 s)

    path = src.path
    with quiet(path, "reading the ISF preamble (RigolWFM)"):
        parsed = _isf._TektronixInternalIsf(KaitaiStream(_io.BytesIO(src.raw)))
        fields = _isf._parse_header(parsed.header_text)
    get = {k: str(v).strip().strip('"') for k, v in fields.items()}
    if get.get("pt_fmt", "Y").upper() == "ENV":
        raise ShotReadError(path, "ISF record has PT_FMT ENV (envelope: min/max pairs per interval), not sampled "
                                  "values; save the waveform in sample or high-res acquisition mode")
    enc = get.get("encdg", "BIN").upper()
    if not enc.startswith("BIN"):
        raise ShotReadError(path, f"ISF curve encoding ENCDG {enc}, only binary (BIN) curves are supported")
    xunit = get.get("xunit", "s")
    if xunit.lower() not in ("s", ""):
        raise ShotReadError(path, f"ISF XUNIT {xunit!r}, expected s (a time record)")
    try:
        nr_pt = int(float(get.get("nr_pt", "nan")))
    except ValueError:
        raise ShotReadError(path, f"ISF NR_PT {get.get('nr_pt')!r}, expected a sample count") from None
    with real_file(src) as fname, quiet(path, "reading the ISF curve (RigolWFM)") as notes:
        w = _isf.from_file(fname)
    data = w.header.channel_data[0]
    if data is None or len(data) != nr_pt:
        got = 0 if data is None else len(data)
        raise ShotReadError(path, f"ISF NR_PT {nr_pt} but the curve holds {got} samples (truncated file?)")
    wfid = get.get("wfid", "")
    name = _tek_channel(wfid)
    unit = get.get("yunit", "V") or "V"
    header = {k.upper(): v for k, v in get.items()}
    if _tek_aliases(wfid, name):
        header["channel_aliases"] = _tek_aliases(wfid, name)
    if notes:
        header["library_notes"] = list(notes)
    t = uniform_time(path, nr_pt, w.header.x_origin, w.header.x_increment)
    return [make_shot(path, "tektronix-isf", t, {name: data}, {name: unit}, header, 1, 1)]
