"""Native ldvkit shot CSV: ``# key: value`` header lines, then ``time_s,ldv_V,trigger_V`` and data.

Layout (version 1)::

    # ldvkit_shot: 1
    # particle: 3
    # repetition: 2
    # sample_rate_hz: 1000000.0
    # angle_deg: 45.0
    # scale_m_s_per_V: 0.125
    # striker_velocity_m_s: 0.9413
    # case: R1                  (optional)
    # source: synth seed 7       (optional)
    time_s,ldv_V,trigger_V
    -0.000199637,0.0048828125,-0.009765625
    ...

Keys whose value is unknown are left out when writing (a missing ``striker_velocity_m_s`` means
unknown).  Numbers are written as the shortest text that reads back to the same float64 (exact
round trip), or with ``digits`` significant digits when asked.  Time is on the recorder's own axis.

In the :class:`~ldvkit.shot.Shot` the channels are named ``ldv`` and ``trigger`` (unit V), and
``meta.ldv_channel`` / ``meta.trigger_channel`` are set from these column roles, whatever
``experiment.toml`` calls the channels of instrument files.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..shot import Shot, ShotMeta
from ._common import ShotReadError, check_interval, check_time, load_text, parse_block
from .formats._util import write_text

__all__ = ["read_native", "write_native", "format_native", "NATIVE_COLUMNS", "NATIVE_VERSION"]

NATIVE_VERSION = 1
NATIVE_COLUMNS = ("time_s", "ldv_V", "trigger_V")
_INT_KEYS = ("particle", "repetition")
_FLOAT_KEYS = ("sample_rate_hz", "angle_deg", "scale_m_s_per_V", "striker_velocity_m_s")
_STR_KEYS = ("case", "source")


def parse_native_header(path, lines: list[str]) -> tuple[dict, int]:
    """Header dict (strings) and the index of the first non-comment line."""
    header = {}
    i = 0
    while i < len(lines) and lines[i].lstrip().startswith("#"):
        body = lines[i].lstrip()[1:]
        if ":" not in body:
            if body.strip():
                raise ShotReadError(path, f"header line {body.strip()[:40]!r} is not '# key: value'", line=i + 1)
            i += 1
            continue
        k, v = body.split(":", 1)
        k = k.strip()
        if k in header:
            raise ShotReadError(path, f"header key {k!r} given twice", line=i + 1)
        header[k] = v.strip()
        i += 1
    return header, i


def read_native(path, text: str | None = None) -> list[Shot]:
    """Read a native ldvkit shot CSV (one record).

    Parameters
    ----------
    path : str or Path
        ``.csv`` or ``.csv.gz`` file.
    text : str, optional
        Already decoded content.

    Returns
    -------
    list of Shot
        One shot: channels ``ldv`` and ``trigger`` (V), time in s.

    Raises
    ------
    ShotReadError
        Missing/unknown version, bad header value, wrong column header, bad data cell, time not
        strictly increasing, or ``sample_rate_hz`` disagreeing with the time column.
    """
    if text is None:
        text = load_text(path)
    # header: the '#' lines and the column header, found without splitting the whole file
    head_lines = []
    pos = 0
    while True:
        nl = text.find("\n", pos)
        if nl < 0:
            head_lines.append(text[pos:].rstrip("\r"))
            pos = len(text)
            break
        ln = text[pos:nl].rstrip("\r")
        head_lines.append(ln)
        pos = nl + 1
        if not ln.lstrip().startswith("#"):
            break
    lines = head_lines
    header, i = parse_native_header(path, lines)
    if "ldvkit_shot" not in header:
        raise ShotReadError(path, "no '# ldvkit_shot: 1' header line; not a native ldvkit shot file", line=1)
    if header["ldvkit_shot"] != str(NATIVE_VERSION):
        raise ShotReadError(path, f"ldvkit_shot format version {header['ldvkit_shot']!r}, expected "
                                  f"{NATIVE_VERSION}", line=1 + list(header).index("ldvkit_shot"))
    keys = list(header)

    def line_of(k):
        return 1 + keys.index(k)

    values = {}
    for k in _INT_KEYS:
        if k in header and header[k] not in ("", "none", "None"):
            try:
                v = int(header[k])
            except ValueError:
                raise ShotReadError(path, f"{k} = {header[k]!r}, expected a positive integer",
                                    line=line_of(k)) from None
            if v < 1:
                raise ShotReadError(path, f"{k} = {v}, expected a positive integer (1-based)", line=line_of(k))
            values[k] = v
    for k in _FLOAT_KEYS:
        if k in header and header[k] not in ("", "none", "None"):
            try:
                v = float(header[k])
            except ValueError:
                raise ShotReadError(path, f"{k} = {header[k]!r}, expected a number", line=line_of(k)) from None
            if not math.isfinite(v):
                raise ShotReadError(path, f"{k} = {header[k]!r}, expected a finite number", line=line_of(k))
            values[k] = v
    if i >= len(lines) or not lines[i].strip():
        raise ShotReadError(path, f"no column header after the '#' lines, expected {','.join(NATIVE_COLUMNS)}",
                            line=i + 1)
    cols = [c.strip() for c in lines[i].split(",")]
    if tuple(cols) != NATIVE_COLUMNS:
        raise ShotReadError(path, f"column header {lines[i].strip()[:80]!r}, expected {','.join(NATIVE_COLUMNS)}",
                            line=i + 1)
    data = parse_block(path, text[pos:], i + 2, 3, (0, 1, 2), names=NATIVE_COLUMNS)
    t = data[:, 0].copy()
    check_time(path, t, i + 2)
    if "sample_rate_hz" in values:
        fs = values["sample_rate_hz"]
        if fs <= 0:
            raise ShotReadError(path, f"sample_rate_hz = {fs!r}, expected a positive rate", line=line_of("sample_rate_hz"))
        check_interval(path, t, 1.0 / fs, what="sample interval (1/sample_rate_hz)", line=line_of("sample_rate_hz"))
    meta = ShotMeta(particle=values.get("particle"), repetition=values.get("repetition"),
                    angle_deg=values.get("angle_deg"), scale_m_s_per_V=values.get("scale_m_s_per_V"),
                    striker_velocity_m_s=values.get("striker_velocity_m_s"), ldv_channel="ldv",
                    trigger_channel="trigger", source=str(path), format="native",
                    case=header.get("case") or None, header=header)
    return [Shot(t, {"ldv": data[:, 1].copy(), "trigger": data[:, 2].copy()}, {"ldv": "V", "trigger": "V"}, meta)]


def _fmt_column(a: np.ndarray, digits: int | None):
    if digits is None:
        return [repr(x) for x in a.tolist()]
    f = f"%.{int(digits)}g"
    return [f % x for x in a.tolist()]


def format_columns(columns, digits: int | None = None, sep: str = ",") -> str:
    """Rows of the given 1-D arrays as text lines (shortest round-trip floats or `digits` significant digits)."""
    cols = [_fmt_column(np.asarray(c, dtype=np.float64), digits) for c in columns]
    return "\n".join(sep.join(row) for row in zip(*cols)) + "\n"


def format_native(shot: Shot, *, digits: int | None = None) -> str:
    """The native CSV text of `shot` (see module docstring)."""
    ldv = shot.ldv
    trig = shot.trigger
    for role, name in (("LDV", shot.meta.ldv_channel), ("trigger", shot.meta.trigger_channel)):
        unit = shot.units.get(name, "V")
        if unit != "V":
            raise ValueError(f"native shot files hold volts; {role} channel {name!r} of {shot.label} is in {unit!r}")
    for name, a in (("time", shot.time), ("ldv", ldv), ("trigger", trig)):
        nan = np.isnan(a)
        if nan.any():
            raise ValueError(f"{name} of {shot.label} has NaN at sample {int(np.argmax(nan))}; native files hold "
                             "numbers (use +-inf for over-range)")
    if shot.n_samples < 1:
        raise ValueError(f"{shot.label} has no samples")
    m = shot.meta
    head = [("ldvkit_shot", str(NATIVE_VERSION))]
    for k in ("particle", "repetition"):
        v = getattr(m, k)
        if v is not None:
            head.append((k, str(int(v))))
    if shot.n_samples >= 2:
        head.append(("sample_rate_hz", repr(float(shot.sample_rate))))
    for k in ("angle_deg", "scale_m_s_per_V", "striker_velocity_m_s"):
        v = getattr(m, k)
        if v is not None:
            head.append((k, repr(float(v))))
    for k in _STR_KEYS:
        v = getattr(m, k)
        if v:
            v = str(v).replace("\r", " ").replace("\n", " ")
            head.append((k, v))
    out = "".join(f"# {k}: {v}\n" for k, v in head)
    out += ",".join(NATIVE_COLUMNS) + "\n"
    out += format_columns((shot.time, ldv, trig), digits)
    return out


def write_native(shot: Shot, path, *, digits: int | None = None) -> list[Path]:
    """Write `shot` as a native CSV (gzip when `path` ends in ``.gz``), atomically."""
    return [write_text(path, format_native(shot, digits=digits))]
