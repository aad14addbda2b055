"""Generic delimited text (one header row of names, then numbers): reader."""
from __future__ import annotations

import re

from ...shot import Shot
from .._common import ShotReadError, check_time, parse_block, split_lines
from ._util import _meta, _sniff_sep, time_factor, _volts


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


def detect(lines) -> bool:
    """Anything with a header row and a data row that no instrument reader claimed (the last resort)."""
    return len(lines) > 1 and not lines[0].strip().startswith("#")
