"""LeCroy CSV waveform exports: detection and reader."""
from __future__ import annotations

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block, parse_number, split_lines
from ._util import _meta, _num, _volts, time_factor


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
