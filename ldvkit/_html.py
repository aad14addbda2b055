"""Small HTML tables for Jupyter (``_repr_html_`` of ShotSet, Processed, SurfaceMap); every text is escaped."""
from __future__ import annotations

import html

__all__ = ["table"]

_STYLE = ("border-collapse:collapse;font-size:90%", "text-align:left;padding:1px 10px 1px 0;vertical-align:top",
          "text-align:left;padding:1px 10px 1px 0;font-weight:bold")


def table(title, rows, header=None) -> str:
    """An HTML table: a bold ``title`` line, then ``rows`` (each a sequence of cells; str() of each is escaped).

    Parameters
    ----------
    title : str
    rows : sequence of sequence
    header : sequence of str, optional
        Column titles.

    Returns
    -------
    str
    """
    out = [f'<div><b>{html.escape(str(title))}</b><table style="{_STYLE[0]}">']
    if header:
        out.append("<tr>" + "".join(f'<th style="{_STYLE[2]}">{html.escape(str(h))}</th>' for h in header) + "</tr>")
    for row in rows:
        out.append("<tr>" + "".join(f'<td style="{_STYLE[1]}">{html.escape(str(c))}</td>' for c in row) + "</tr>")
    out.append("</table></div>")
    return "".join(out)
