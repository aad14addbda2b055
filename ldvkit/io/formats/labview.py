"""NI LabVIEW measurement files (.lvm): detection and reader."""
from __future__ import annotations

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block
from ._util import _meta, _num


# ---------------------------------------------------------------------------------------- LabVIEW LVM
_EOH = "***End_of_Header***"


def _lvm_interval(path, t, delta_x, ns, where, notes):
    """The sample interval to report for an X_Value column: Delta_X when consistent, None when irregular.

    Irregular: some sample lies more than 10 % of a mean step off the uniform grid through the first and
    last samples (single-point writes timed by software); then no interval is made up (None, with a note).
    A uniform column must agree with Delta_X (relative 1e-3) when a write held more than one sample
    (``Samples`` > 1); with one-sample writes LabVIEW writes ``Delta_X 1``, and the column's step is used.
    """
    if t.size < 2:
        return delta_x if delta_x > 0 else None
    step = (t[-1] - t[0]) / (t.size - 1)
    off = np.abs(t - (t[0] + np.arange(t.size) * step))
    if not step > 0 or off.max() > 0.1 * step:
        d = np.diff(t)
        notes.append(f"X_Value column is not uniform (steps {d.min():.6g} .. {d.max():.6g} s, a sample up to "
                     f"{off.max() / step if step > 0 else float('inf'):.3g} steps off a uniform grid): irregular "
                     "sampling, no sample interval")
        return None
    if ns > 1:
        check_interval(path, t, delta_x, what="Delta_X", line=where["Delta_X"])
        return delta_x
    if delta_x > 0 and abs(step - delta_x) <= 1e-3 * delta_x:
        return delta_x
    return float(step)


def read_lvm(path, text, **options) -> list[Shot]:
    """NI LabVIEW measurement file (.lvm): file header, then one or more segments (one record each).

    ``X_Columns No``: there is no time column and t = X0 + n * Delta_X.  ``X_Columns One``: the
    first column is the time (checked against Delta_X only when a write held more than one sample,
    ``Samples`` > 1; LabVIEW writes ``Delta_X 1`` for one-sample writes); an irregular column
    (single-point writes) is kept as written, with ``meta.header["sample_interval_s"]`` None and a note
    (otherwise it is the Delta_X, or the column's step for one-sample writes).  ``Samples`` is the count
    of the first write, not of the rows (LabVIEW's "one header only" mode appends later writes): every row
    present is read and a difference is a note in ``meta.header["notes"]``; a row cut mid-way is an error.  The trailing ``Comment``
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
        notes = []
        if ns and data.shape[0] != ns:
            notes.append(f"segment header says Samples {ns} (the samples of the first write), the segment has "
                         f"{data.shape[0]} rows: every row present is read")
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
            dt_hdr = _lvm_interval(path, t, dx[0], ns, where, notes)
            vals = data[:, 1::2]
        elif xcols == "One":
            t = data[:, 0].copy()
            dt_hdr = _lvm_interval(path, t, dx[0], ns, where, notes)
            vals = data[:, 1:]
        else:
            if not dx[0] > 0:
                raise ShotReadError(path, f"Delta_X {dx[0]!r}, expected a positive interval", line=where["Delta_X"])
            t = x0[0] + np.arange(data.shape[0]) * dx[0]
            dt_hdr = dx[0]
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
        header["sample_interval_s"] = dt_hdr
        if notes:
            header["notes"] = notes
        shots.append(Shot(t, {c: vals[:, m].copy() for m, c in enumerate(kept)}, un,
                          _meta(path, "labview-lvm", header, k, n)))
    return shots


def detect(lines) -> bool:
    """First line ``LabVIEW Measurement``."""
    return bool(lines) and lines[0].strip().startswith("LabVIEW Measurement")
