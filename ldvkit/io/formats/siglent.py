"""Siglent SDS CSV exports: detection and reader."""
from __future__ import annotations


from ...shot import Shot
from .._common import ShotReadError, check_time, parse_block, split_lines
from ._util import _meta, _volts


# ---------------------------------------------------------------------------------------- Siglent
def is_siglent(lines) -> bool:
    """Whether the first lines are a Siglent SDS CSV (``Record Length,Analog:N`` or ``Source,CH1`` then
    ``Second,Volt``/``Second,Value``)."""
    for i, ln in enumerate(lines[:40]):
        f = [x.strip() for x in ln.split(",")]
        if f[0].lower() == "second" and len(f) >= 2 and f[1].lower() in ("volt", "value", "v"):
            return i > 0 and (lines[0].startswith("Record Length,Analog:") or
                              lines[i - 1].split(",")[0].strip() == "Source")
    return False


def read_siglent(path, text, **options) -> list[Shot]:
    """Siglent SDS CSV: optional key,value header (``Record Length,Analog:N``, ``Sample Interval,Analog:dt``,
    ``Vertical Units,CH1:V,CH2:V``, ``Vertical Scale,CH1: 0.05``), ``Source,CH1,CH2``, ``Second,Value,Value``,
    then time,value rows (``+`` signs accepted).

    Channels are named by the ``Source`` line, else by the ``CHn:`` prefixes of ``Vertical Units`` /
    ``Vertical Scale``.  Units from ``Vertical Units`` (``CH1:V``), else V.  The header's record length
    and interval are kept in ``meta.header`` but not enforced: Siglent files are known to disagree with
    their own ``Record Length``; the time column is checked to increase.
    """
    lines = split_lines(text)
    header, where = {}, {}
    h = None
    for i, ln in enumerate(lines):
        f = [x.strip() for x in ln.split(",")]
        if f[0].lower() == "second":
            h = i
            break
        if f[0]:
            header[f[0]] = ",".join(x for x in f[1:] if x)
            where[f[0]] = i + 1
    if h is None:
        raise ShotReadError(path, "no 'Second,Volt' (or 'Second,Value') column header line (Siglent CSV)")
    cols = [x.strip() for x in lines[h].split(",")]
    while cols and not cols[-1]:
        cols.pop()
    n_ch = len(cols) - 1
    if n_ch < 1:
        raise ShotReadError(path, f"column header {lines[h]!r}, expected Second and one Volt/Value per channel",
                            line=h + 1)

    def prefixed(key):
        out = {}
        for item in header.get(key, "").split(","):
            if ":" in item:
                c, v = item.split(":", 1)
                if c.strip() and c.strip() != "Analog":
                    out[c.strip()] = v.strip()
        return out

    if "Source" in header:
        names = [x for x in header["Source"].split(",") if x]
    else:
        names = list(prefixed("Vertical Units")) or list(prefixed("Vertical Scale"))
    if not names and n_ch == 1:
        names = ["CH1"]
    if len(names) != n_ch:
        raise ShotReadError(path, f"{n_ch} value columns but the header names {len(names)} channels ({names}); "
                                  "expected a Source line naming each column", line=where.get("Source", h + 1))
    vunits = prefixed("Vertical Units")
    n_fields = max(lines[h + 1].count(",") + 1 if h + 1 < len(lines) else 0, len(cols))
    data = parse_block(path, lines[h + 1:], h + 2, n_fields, range(len(cols)), names=["Second"] + names,
                       named=len(cols))
    t = data[:, 0].copy()
    check_time(path, t, h + 2)
    ch, un = {}, {}
    for j, c in enumerate(names, start=1):
        u, k = _volts(vunits.get(c, cols[j] if cols[j].lower() == "volt" else "V"))
        ch[c] = data[:, j] * k
        un[c] = u
    return [Shot(t, ch, un, _meta(path, "siglent", header))]


def detect(lines) -> bool:
    """See :func:`is_siglent`."""
    return is_siglent(lines)
