"""PicoScope 6/7 CSV exports: detection, reader, writer."""
from __future__ import annotations

import numpy as np

from ...shot import Shot
from .._common import ShotReadError, check_interval, check_time, parse_block, parse_number, split_lines
from ._util import _meta, _num, _volts, time_factor
from ._util import _rows, _sniff_sep, _units_row, _values, ordered_channels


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


