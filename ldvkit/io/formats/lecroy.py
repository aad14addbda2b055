"""LeCroy CSV waveform exports: detection and reader."""
from __future__ import annotations

import io as _io

import numpy as np
from kaitaistruct import KaitaiStream

from ...shot import Shot
from .._common import ShotReadError, check_time, parse_block, split_lines
from ._binary import make_shot, quiet, real_file, uniform_time
from ._util import _meta, _num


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


def detect(lines) -> bool:
    """First line starts with ``LECROY``."""
    return bool(lines) and lines[0].strip().upper().startswith("LECROY")


# ---------------------------------------------------------------------------------------- LeCroy .trc (binary)
_RECORD_TYPES = {0: "single_sweep", 1: "interleaved", 2: "histogram", 3: "graph", 4: "filter_coefficient",
                 5: "complex", 6: "extrema", 7: "sequence_obsolete", 8: "centered_ris", 9: "peak_detect"}
_TRC_REFUSED = {"histogram": "a histogram", "graph": "a graph", "filter_coefficient": "filter coefficients",
                "complex": "a complex (FFT) record", "extrema": "an extrema (envelope, min/max) record",
                "peak_detect": "a peak-detect (min/max pairs) record"}


def sniff_trc(raw: bytes, path) -> bool:
    """``WAVEDESC`` in the first 8 kB (at byte 0 or after a SCPI ``#9...`` prefix), whatever the extension."""
    pos = raw.find(b"WAVEDESC", 0, 8192)
    return pos >= 0 and len(raw) > pos + 34


def _trc_wavedesc(data: bytes):
    """The WAVEDESC block parsed by RigolWFM's Kaitai parser of the file's template and byte order."""
    from RigolWFM import lecroy as _lc  # lazy: RigolWFM loads matplotlib (~0.6 s)

    payload = data[_lc._find_wavedesc(data):]
    is_le = payload[34] == 1
    template = payload[16:32].split(b"\x00")[0].decode("ascii", errors="ignore").strip()
    if template == "LECROY_1_0":
        cls = _lc._Lecroy10Le if is_le else _lc._Lecroy10Be
    else:
        cls = _lc._Lecroy23Le if is_le else _lc._Lecroy23Be
    raw = cls(KaitaiStream(_io.BytesIO(payload)))
    return raw, raw.wavedesc, template


def _text_field(v) -> str:
    if isinstance(v, bytes):
        v = v.split(b"\x00")[0].decode("latin-1", errors="replace")
    return "" if v is None else str(v).strip()


def read_trc(src, **options) -> list[Shot]:
    """LeCroy binary waveform (``.trc``, also saved as ``.000``), LECROY_2_3 and LECROY_1_0 templates, via RigolWFM.

    The channel is named ``C1``..``C4`` from the WAVEDESC wave source (as LeCroy's CSV and file names do);
    its trace label, instrument name and template go to ``meta.header``.  t = HORIZ_OFFSET + k HORIZ_INTERVAL.
    A sequence-mode file (SUBARRAY_COUNT N > 1) is N records, one per segment, each on its own trigger's
    time axis (t0 = the segment's TRIGGER_OFFSET), with the segment's TRIGGER_TIME (s after the first
    segment's trigger) in ``meta.header["trigger_time_s"]``.  Histograms, extrema/peak-detect records,
    FFT (complex) records and a data block shorter than its header are refused.
    """
    from RigolWFM import lecroy as _lc  # lazy: RigolWFM loads matplotlib (~0.6 s)

    path = src.path
    with quiet(path, "reading the LeCroy WAVEDESC (RigolWFM)") as notes:
        raw, wd, template = _trc_wavedesc(src.raw)
        rtype = _RECORD_TYPES.get(int(wd.record_type), f"record type {int(wd.record_type)}")
        n_decl = int(wd.wave_array_count)
        n_seg = int(getattr(wd, "subarray_count", 1) or 1)
        trig = list(getattr(raw, "trigtime_array", None) or [])
        trig = [(float(e.trigger_time), float(e.trigger_offset)) for e in trig]
        t0, dt = float(wd.horiz_offset), float(wd.horiz_interval)
        label = _text_field(getattr(wd, "trace_label", ""))
        instrument = _text_field(getattr(wd, "instrument_name", ""))
        vunit = _text_field(getattr(wd, "vertical_unit", "")) or "V"
        hunit = _text_field(getattr(wd, "horiz_unit", "")) or "s"
    if rtype in _TRC_REFUSED:
        raise ShotReadError(path, f"LeCroy record type {rtype!r}: {_TRC_REFUSED[rtype]}, not a sampled waveform; "
                                  "save the channel trace in normal (single sweep or sequence) mode")
    if hunit not in ("s", "S"):
        raise ShotReadError(path, f"LeCroy horizontal unit {hunit!r}, expected s (a time record)")
    with real_file(src) as fname, quiet(path, "reading the LeCroy samples (RigolWFM)") as notes2:
        w = _lc.from_file(fname)
    slots = [i for i, c in enumerate(w.header.ch) if c.enabled and w.header.channel_data[i] is not None]
    if len(slots) != 1:
        raise ShotReadError(path, f"LeCroy file holds {len(slots)} channel traces, expected one")
    volts = np.asarray(w.header.channel_data[slots[0]], dtype=np.float64)
    name = f"C{slots[0] + 1}"
    if volts.size != n_decl:
        raise ShotReadError(path, f"LeCroy WAVE_ARRAY_COUNT {n_decl} but {volts.size} samples in the data block "
                                  "(truncated file?)")
    if n_seg < 1 or n_decl % n_seg:
        raise ShotReadError(path, f"{n_decl} samples do not divide into SUBARRAY_COUNT {n_seg} segments")
    size = n_decl // n_seg
    if n_seg > 1 and len(trig) != n_seg:
        raise ShotReadError(path, f"sequence of {n_seg} segments but {len(trig)} TRIGTIME entries "
                                  "(truncated or damaged file?)")
    header = {"instrument": instrument, "template": template, "trace_label": label, "record_type": rtype,
              "wave_source": name, "horiz_offset": repr(t0), "horiz_interval": repr(dt), "vertical_unit": vunit}
    if notes or notes2:
        header["library_notes"] = list(notes) + list(notes2)
    shots = []
    for k in range(n_seg):
        h = dict(header)
        if n_seg > 1:
            h.update(segment=k + 1, trigger_time_s=trig[k][0], trigger_offset_s=trig[k][1])
            tk = uniform_time(path, size, trig[k][1], dt, f"segment {k + 1}")
        else:
            tk = uniform_time(path, size, t0, dt)
        shots.append(make_shot(path, "lecroy-trc", tk, {name: volts[k * size:(k + 1) * size]}, {name: vunit}, h,
                               k + 1, n_seg))
    return shots
