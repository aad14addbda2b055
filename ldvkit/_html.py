"""Escaped HTML: the report page (:class:`Page`) and the small tables of ``_repr_html_`` (:func:`table`).

A page is one self-contained HTML document, figures embedded as base64 data URIs (the report, ``ldvkit fit``'s
fit.html and the paper page are built with it; this leaf module imports nothing of ldvkit).

Every string that comes from data (file names, header values, reasons, experiment text) passes
through :func:`esc` (``html.escape`` with quotes) before it enters the page; markup is only ever
written by this module.  A Content-Security-Policy allows no network access at all and only the
page's own script (by hash), so even a slip in escaping could not run foreign code or fetch
anything.  The script marks ``<html data-figures-ready="N">`` once all N images have decoded
(``naturalWidth > 0``), which the browser test reads back.
"""
from __future__ import annotations

import base64
import hashlib
import html

__all__ = ["esc", "data_uri", "Page", "READY_SCRIPT", "table"]

#: Sets data-figures-ready on <html> once every image decoded ("error:K" when K failed).
READY_SCRIPT = """(function () {
  function check() {
    var imgs = Array.prototype.slice.call(document.images);
    var bad = imgs.filter(function (im) { return !(im.complete && im.naturalWidth > 0); });
    document.documentElement.setAttribute("data-figures-ready",
      bad.length === 0 ? String(imgs.length) : "error:" + bad.length);
  }
  if (document.readyState === "complete") { check(); } else { window.addEventListener("load", check); }
})();"""

CSS = """
body { font-family: Georgia, 'DejaVu Serif', serif; max-width: 60rem; margin: 1.5rem auto; padding: 0 1rem;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5rem; margin-bottom: 0.2rem; } h2 { font-size: 1.2rem; border-bottom: 1px solid #bbb;
  margin-top: 2rem; } h3 { font-size: 1.0rem; }
.meta { color: #555; font-size: 0.85rem; }
table { border-collapse: collapse; font-size: 0.85rem; margin: 0.5rem 0; }
th, td { border: 1px solid #ccc; padding: 0.15rem 0.45rem; text-align: left; vertical-align: top; }
th { background: #f1f1f1; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.rejected td { background: #fbeaea; }
figure { margin: 1rem 0; } figure img { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85rem; color: #333; margin-top: 0.3rem; }
pre { background: #f7f7f7; padding: 0.5rem; overflow-x: auto; font-size: 0.8rem; }
.note { background: #fff7e0; border-left: 3px solid #e0a800; padding: 0.3rem 0.6rem; font-size: 0.9rem; }
nav ol { columns: 2; font-size: 0.9rem; }
.banner { border: 2px solid; border-radius: 4px; padding: 0.4rem 0.8rem; margin: 0.8rem 0; }
.banner.error { background: #fdecea; border-color: #c62828; color: #7f1010; }
.banner.warning { background: #fff4e0; border-color: #e08a00; color: #5a3b00; }
.banner ul { margin: 0.2rem 0 0.2rem 1.2rem; padding: 0; } .banner strong { display: block; }
p.small { font-size: 0.8rem; color: #555; margin: 0.2rem 0; }
@media print { nav { display: none; } body { max-width: none; } figure { break-inside: avoid; } }
"""


def esc(value) -> str:
    """``html.escape(str(value), quote=True)``; None becomes an em dash."""
    if value is None:
        return "\u2014"
    return html.escape(str(value), quote=True)


def data_uri(png: bytes, mime: str = "image/png") -> str:
    """A ``data:`` URI embedding ``png``."""
    return f"data:{mime};base64," + base64.b64encode(png).decode("ascii")


def _csp() -> str:
    digest = base64.b64encode(hashlib.sha256(READY_SCRIPT.encode("utf-8")).digest()).decode("ascii")
    return (f"default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
            f"script-src 'sha256-{digest}'; base-uri 'none'; form-action 'none'")


class Page:
    """Accumulates escaped HTML fragments; :meth:`render` returns the whole document.

    Methods that take ``text`` escape it; :meth:`raw` is only for markup built here.
    """

    def __init__(self, title: str):
        self.title = title
        self._parts: list[str] = []
        self._toc: list[tuple[str, str]] = []

    def raw(self, markup: str) -> "Page":
        self._parts.append(markup)
        return self

    def h1(self, text) -> "Page":
        return self.raw(f"<h1>{esc(text)}</h1>")

    def section(self, anchor: str, text) -> "Page":
        anchor = "".join(ch for ch in str(anchor) if ch.isalnum() or ch in "-_")
        self._toc.append((anchor, str(text)))
        return self.raw(f'<h2 id="{esc(anchor)}">{esc(text)}</h2>')

    def h3(self, text) -> "Page":
        return self.raw(f"<h3>{esc(text)}</h3>")

    def p(self, text, cls: str | None = None) -> "Page":
        c = f' class="{esc(cls)}"' if cls else ""
        return self.raw(f"<p{c}>{esc(text)}</p>")

    def note(self, text) -> "Page":
        return self.p(text, "note")

    def pre(self, text) -> "Page":
        return self.raw(f"<pre>{esc(text)}</pre>")

    def items(self, values) -> "Page":
        return self.raw("<ul>" + "".join(f"<li>{esc(v)}</li>" for v in values) + "</ul>")

    def table(self, header, rows, *, row_classes=None, numeric=(), caption=None) -> "Page":
        """A table; every cell escaped.  ``numeric``: column indices aligned right."""
        out = ["<table>"]
        if caption:
            out.append(f"<caption>{esc(caption)}</caption>")
        out.append("<thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr></thead><tbody>")
        for i, row in enumerate(rows):
            cls = row_classes[i] if row_classes else None
            tr = f'<tr class="{esc(cls)}">' if cls else "<tr>"
            cells = "".join(f'<td class="num">{esc(c)}</td>' if j in numeric else f"<td>{esc(c)}</td>"
                            for j, c in enumerate(row))
            out.append(tr + cells + "</tr>")
        out.append("</tbody></table>")
        return self.raw("".join(out))

    def figure(self, png: bytes, caption, alt=None, name: str | None = None) -> "Page":
        alt = caption if alt is None else alt
        ident = f' id="fig-{esc(name)}"' if name else ""
        return self.raw(f'<figure{ident}><img src="{data_uri(png)}" alt="{esc(alt)}">'
                        f"<figcaption>{esc(caption)}</figcaption></figure>")

    def banner(self, severity: str, heading, lines) -> "Page":
        """A coloured box (``severity`` "error" or "warning") with a heading and one item per line."""
        cls = "error" if severity == "error" else "warning"
        items = "".join(f"<li>{esc(x)}</li>" for x in lines)
        return self.raw(f'<div class="banner {cls}" role="alert"><strong>{esc(heading)}</strong><ul>{items}</ul></div>')

    def small(self, text) -> "Page":
        """A small note (trivia that does not change the physics)."""
        return self.p(text, "small")

    def details(self, summary_text, inner: "Page") -> "Page":
        return self.raw(f"<details><summary>{esc(summary_text)}</summary>{''.join(inner._parts)}</details>")

    def render(self) -> str:
        toc = "".join(f'<li><a href="#{esc(a)}">{esc(t)}</a></li>' for a, t in self._toc)
        nav = f'<nav><ol>{toc}</ol></nav>' if toc else ""
        body = "\n".join(self._parts)
        # the first <h1> stays above the table of contents
        head, sep, rest = body.partition("</h1>")
        body = head + sep + "\n" + nav + rest if sep else nav + body
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                f'<meta http-equiv="Content-Security-Policy" content="{esc(_csp())}">\n'
                '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
                f"<title>{esc(self.title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}\n"
                f"<script>{READY_SCRIPT}</script>\n</body>\n</html>\n")


# ---- small tables for Jupyter (``_repr_html_`` of ShotSet, Processed, SurfaceMap) -----------------------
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
