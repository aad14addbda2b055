"""Reading and writing one shot file: format detection, :func:`read_records`, :func:`read_shot`, :func:`write_shot`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..shot import Shot
from ._common import ShotReadError, open_bytes
from .formats._registry import REGISTRY, WRITERS, Source, by_name, writer
from .native import read_native, format_native
from ._writers import (format_keysight, format_picoscope, format_tektronix, format_tektronix_tds, tds_paths,
                       write_bytes, write_text)

__all__ = ["FORMATS", "WRITE_FORMATS", "detect_format", "read_records", "read_shot", "write_shot"]

#: Reader formats, by name.
FORMATS = ("native", "tektronix-tds", "tektronix-mso", "keysight", "rigol", "siglent", "picoscope", "lecroy",
           "generic-csv", "labview-lvm", "tdms",
           "rigol-wfm", "rigol-bin", "tektronix-wfm", "tektronix-isf", "lecroy-trc", "keysight-bin", "uff58",
           "picoscope-mat")
#: Writer formats, by name.
WRITE_FORMATS = tuple(w.name for w in WRITERS)

_TEXT_BYTES = bytes(range(32, 256)) + b"\t\n\r"
_BINARY_UNKNOWN = ("looks like a binary file of no format ldvkit reads (control bytes in the first 4 kB); binary "
                   "formats read: Rigol .wfm/.bin, Tektronix .wfm/.isf, LeCroy .trc, Keysight .bin, UFF58 (.uff), "
                   "PicoScope .mat, TDMS; otherwise export CSV")
_NOT_RECOGNIZED = ("format not recognized (expected a native ldvkit shot, an instrument CSV export, "
                   "a LabVIEW .lvm or a TDMS file)")


def _detect(src: Source) -> str:
    """Walk :data:`~ldvkit.io.formats.REGISTRY`: raw-byte sniffers first, then the text detectors in order."""
    for f in REGISTRY:
        if f.sniff is not None and f.sniff(src.raw, src.path):
            if f.refusal:
                f.read(src)         # raises the reason and what to do instead
            return f.name
    if src.raw.strip() and src.raw[:4096].translate(None, _TEXT_BYTES):
        raise ShotReadError(src.path, _BINARY_UNKNOWN)
    lines = src.head_lines()
    for f in REGISTRY:
        if f.detect is not None and f.detect(lines):
            return f.name
    raise ShotReadError(src.path, _NOT_RECOGNIZED, line=1)


def detect_format(path) -> str:
    """Name of the format of `path`, by content (``.gz`` transparent).

    Returns
    -------
    str
        One of :data:`FORMATS`.

    Raises
    ------
    ShotReadError
        Empty, binary (other than TDMS) or unrecognized content.
    """
    return _detect(Source(path, open_bytes(path)))


def _apply_columns(shots, columns, path):
    out = []
    for s in shots:
        missing = [v for k, v in columns.items() if v not in s.channels]
        if missing:
            raise ShotReadError(path, f"columns= names channels {missing} not in the file; channels are "
                                      f"{list(s.channels)}")
        s.channels = {k: s.channels[v] for k, v in columns.items()}
        s.units = {k: s.units[v] for k, v in columns.items()}
        out.append(s)
    return out


def _read_one(path, fmt=None, columns=None, **options) -> list[Shot]:
    path_s = str(path)
    if not Path(path).exists():
        raise FileNotFoundError(f"{path_s}: no such file")
    src = Source(path_s, open_bytes(path))
    if fmt is None:
        fmt = _detect(src)
    elif fmt not in FORMATS:
        raise ValueError(f"Unknown format: {fmt!r}; use one of {', '.join(FORMATS)}")
    entry = by_name(fmt)
    if fmt == "generic-csv":
        return entry.read(src, columns=columns, **options)
    shots = entry.read(src, **options)
    if columns:
        cols = {k: v for k, v in columns.items() if k != "time"}
        shots = _apply_columns(shots, cols, path_s)
    return shots


def _merge(paths, shots_per_file) -> Shot:
    base = shots_per_file[0]
    t = base.time
    channels, units = {}, {}
    for k, (p, s) in enumerate(zip(paths, shots_per_file), start=1):
        if s.n_samples != base.n_samples or not np.allclose(s.time, t, rtol=0,
                                                             atol=1e-6 * abs(base.sample_interval or 0.0)):
            raise ShotReadError(p, f"time axis ({s.n_samples} samples from {s.t0!r} s, interval "
                                   f"{s.sample_interval!r} s) differs from that of {paths[0]} ({base.n_samples} "
                                   f"samples from {base.t0!r} s, interval {base.sample_interval!r} s); "
                                   "per-channel files of one shot must share the time axis")
        for name, a in s.channels.items():
            new = name if name not in channels else f"{name}_{k}"
            channels[new] = a
            units[new] = s.units[name]
    meta = base.meta
    meta.source = "+".join(str(p) for p in paths)
    meta.header = {str(p): s.meta.header for p, s in zip(paths, shots_per_file)}
    return Shot(t, channels, units, meta)


def read_records(path_or_paths, *, format=None, columns=None, **options) -> list[Shot]:  # noqa: A002
    """Every record of a shot file (or of per-channel files of one acquisition).

    Parameters
    ----------
    path_or_paths : str, Path, or list/tuple of them
        One file, or the per-channel files of one acquisition (e.g. Tektronix TDS
        ``F0000CH1.CSV``, ``F0000CH2.CSV``): their channels are merged into one shot.  A channel
        name that repeats in a later file gets the suffix ``_k`` (k = 1-based file position).
    format : str, optional
        One of :data:`FORMATS`; detected from the content when None.
    columns : dict of str to str, optional
        ``{name in the Shot: name in the file}``: selects and renames channels; for generic CSV the
        key ``"time"`` names the time column (see :func:`ldvkit.io.formats.read_generic`).
    **options
        Passed to the format's reader.

    Returns
    -------
    list of Shot
        One per record (segments, LVM segments, TDMS groups); ``meta.record`` = k (1-based) and
        ``meta.source`` = ``file#k`` when the file holds several, else ``meta.record`` None and
        ``meta.source`` = the file.

    Raises
    ------
    ShotReadError
        A file that cannot be read (names the file, line and column); per-channel files whose
        time axes differ (names both).
    FileNotFoundError
        A missing file.
    """
    if isinstance(path_or_paths, (list, tuple)):
        paths = list(path_or_paths)
        if not paths:
            raise ValueError("no files given")
        if len(paths) == 1:
            return read_records(paths[0], format=format, columns=columns, **options)
        per = [_read_one(p, format, None, **options) for p in paths]
        counts = [len(r) for r in per]
        if len(set(counts)) != 1:
            raise ShotReadError(paths[0], f"per-channel files hold different numbers of records "
                                          f"({dict(zip(map(str, paths), counts))})")
        out = []
        for k in range(counts[0]):
            s = _merge(paths, [r[k] for r in per])
            if counts[0] > 1:
                s.meta.record = k + 1
                s.meta.source = "+".join(f"{p}#{k + 1}" for p in paths)
            out.append(s)
        if columns:
            out = _apply_columns(out, {k: v for k, v in columns.items() if k != "time"}, "+".join(map(str, paths)))
        return out
    return _read_one(path_or_paths, format, columns, **options)


def read_shot(path_or_paths, *, format=None, record=None, columns=None, **options) -> Shot:  # noqa: A002
    """Exactly one record of a shot file (see :func:`read_records` for the parameters).

    Parameters
    ----------
    record : int, optional
        1-based record number; required when the file holds several.

    Raises
    ------
    ShotReadError
        The file holds several records and `record` is None (the message gives the count), or the
        record number is out of range.
    """
    shots = read_records(path_or_paths, format=format, columns=columns, **options)
    where = "+".join(map(str, path_or_paths)) if isinstance(path_or_paths, (list, tuple)) else str(path_or_paths)
    if record is None:
        if len(shots) != 1:
            raise ShotReadError(where, f"file holds {len(shots)} records; choose one with record=1..{len(shots)} "
                                       "(or use read_records)")
        return shots[0]
    if not 1 <= int(record) <= len(shots):
        raise ShotReadError(where, f"record {record} requested, file holds {len(shots)} (1..{len(shots)})")
    return shots[int(record) - 1]


def write_shot(shot: Shot, path, *, format="native", digits=None) -> list[Path]:  # noqa: A002
    """Write `shot` to `path` in one of :data:`WRITE_FORMATS` (atomic; gzip when the name ends in ``.gz``).

    Parameters
    ----------
    shot : Shot
    path : str or Path
    format : {"native", "keysight", "tektronix", "tektronix-tds", "picoscope", "keysight-bin", "uff58"}
        ``tektronix`` writes the 4/5/6-series (MSO) CSV: one file per shot with every channel.
        ``tektronix-tds`` writes one TDS file per channel: `path` ``F0000.CSV`` becomes
        ``F0000CH1.CSV`` (LDV), ``F0000CH2.CSV`` (trigger), ...; all paths are returned, LDV first
        (join them with ``+`` in a manifest ``file`` cell).  ``keysight-bin`` (a Keysight/Agilent
        ``.bin``, float32 records) and ``uff58`` (UFF58b, one acquisition) are binary; `path` is used as given.
        Instrument formats put the LDV channel first and the trigger second and name them the
        instrument's way (see :mod:`ldvkit.io._writers`).
    digits : int, optional
        Native format only: significant digits of every value (default: shortest exact round trip).

    Returns
    -------
    list of Path
        The written files (one, or one per channel for ``tektronix-tds``).

    Raises
    ------
    ValueError
        Unknown format; NaN samples; native: LDV/trigger channel not set or not in volts.
    """
    if format not in WRITE_FORMATS:
        raise ValueError(f"Unknown format: {format!r}; use one of {', '.join(WRITE_FORMATS)}")
    w = writer(format)
    if format == "native":
        text = w.format(shot, digits=digits)
    else:
        if digits is not None:
            raise ValueError("digits= applies to the native format only")
        if w.per_channel:
            texts = w.format(shot)
            return [write_text(p, x) for p, x in zip(tds_paths(path, len(texts)), texts)]
        if w.binary:
            return [write_bytes(path, w.format(shot))]
        text = w.format(shot)
    return [write_text(path, text)]
