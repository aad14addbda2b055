"""The report page's content: sections, tables and figures, from the summary and the figure PNGs.

All text from data goes through :class:`ldvkit.report.html.Page`, which escapes it.
"""
from __future__ import annotations

import math

import numpy as np

from .html import Page

__all__ = ["render_page"]

SECTIONS = [
    ("inventory", "Data inventory"),
    ("alignment", "Alignment quality"),
    ("surface", "Surface map"),
    ("frequency", "Frequency map"),
    ("wavenumber", "Wavenumber maps"),
    ("energy", "Leading-pulse energy"),
    ("speed", "Pulse speed and width"),
    ("traces", "Numerical and measured traces"),
]


def _fmt(x, spec=".4g", unit=""):
    if x is None:
        return "n/a"
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(f):
        return "n/a"
    return f"{f:{spec}}{(' ' + unit) if unit else ''}"


def _last_finite(t, y):
    y = np.asarray([np.nan if v is None else v for v in y], dtype=float)
    ok = np.flatnonzero(np.isfinite(y))
    if ok.size == 0:
        return None, None
    return float(t[ok[-1]]), float(y[ok[-1]])


def _window_text(w):
    """The common time window and why (summary.json ``time_window_s``)."""
    if not w or w.get("start") is None:
        return "n/a"
    step = w.get("step")
    return (f"{w['start'] * 1e3:.4g} to {w['stop'] * 1e3:.4g} ms after the impact"
            + (f", step {step * 1e6:.4g} us" if step is not None and math.isfinite(step) else "")
            + (f": {w['reason']}" if w.get("reason") else ""))


def _chain_text(experiment):
    c = experiment.chain
    d = np.asarray(c.diameters_mm, dtype=float)
    uniq = sorted(set(np.round(d, 4)), reverse=True)
    parts = [f"{c.n_beads} beads", "diameters " + " / ".join(f"{u:g} mm" for u in uniq)]
    if len(uniq) == 2:
        parts.append(f"mass ratio m/M = {(uniq[1] / uniq[0]) ** 3:.3f}")
    parts.append(f"E = {c.E_Pa / 1e9:g} GPa, nu = {c.nu:g}, rho = {c.rho_kg_m3:g} kg/m^3")
    parts.append("rigid wall after the last bead" if c.wall else "free far end")
    if c.sensor_mass_g is not None:
        parts.append(f"sensor bead mass {c.sensor_mass_g:g} g")
    return "; ".join(parts)


def render_page(summary, tasks, pngs, experiment, shotset, smap, meas, sim_q, processed=None, fit=None) -> str:
    """The whole HTML document (a string)."""
    folder_name = summary["provenance"]["source_folder"]
    page = Page(f"ldvkit report: {folder_name}")
    page.h1(f"LDV impact experiment report: {folder_name}")
    opts = ", ".join(f"{k}={v}" for k, v in summary["options"].items())
    page.p(f"ldvkit {summary['ldvkit_version']}, created {summary['provenance']['created_utc']}; stitching "
           f"{summary['stitching']}; options: {opts}", "meta")

    # key numbers
    n_flagged = sum(1 for s in summary["shots"] if s["status"] == "ok" and s.get("flags"))
    e = summary["energy"]
    t_last, e_last = _last_finite(np.asarray(e["t_s"]), e["mean"])
    rows = [
        ("chain", _chain_text(experiment)),
        ("striker", f"{experiment.striker.diameter_mm:g} mm, nominal {experiment.striker.velocity_m_s:g} m/s, "
                    f"E0 = {_fmt(summary['E0_J'], '.4g', 'J')}"),
        ("shots", f"{summary['n_shots']} read: {summary['n_ok']} ok, {summary['n_rejected']} rejected; "
                  f"{len(summary['ignored_files'])} files ignored"
                  + (f"; {n_flagged} ok shots flagged (see the shot table)" if n_flagged else "")),
        ("particles measured", _ranges(summary["particles"])),
        ("repetitions", _ranges(summary["repetitions"])),
        ("time window", _window_text(summary.get("time_window_s"))),
        ("leading-pulse energy E/E0", "n/a" if e_last is None else
         f"{e_last:.3f} at {t_last * 1e3:.3f} ms (last time the window fits the measured particles)"),
        ("pulse speed", _fmt(summary["pulse_speed_m_s"], ".1f", "m/s")),
        ("solitary-wave width", _fmt(summary["wavelength_particles"], ".2f", "particles")),
    ]
    sim = summary.get("simulation")
    if sim:
        ts, es = _last_finite(np.asarray(sim["energy"]["t_s"]), sim["energy"]["value"])
        rows += [("simulation", f"{sim['n_beads']} beads, no damping, nominal v0; pulse speed "
                                f"{_fmt(sim['pulse_speed_m_s'], '.1f', 'm/s')}, width "
                                f"{_fmt(sim['wavelength_particles'], '.2f', 'particles')}, E/E0 "
                                + ("n/a" if es is None else f"{es:.3f} at {ts * 1e3:.3f} ms"))]
    page.table(("quantity", "value"), rows)
    for n in summary["notes"]:
        page.note(n)
    if summary.get("warnings"):
        inner = Page("")
        inner.items(summary["warnings"])
        page.details(f"{len(summary['warnings'])} warning(s) while reading and processing (click to expand)", inner)

    by_section = {}
    for t in tasks:
        by_section.setdefault(t.section, []).append(t)

    for anchor, title in SECTIONS:
        page.section(anchor, title)
        if anchor == "inventory":
            _inventory(page, summary, shotset)
        for t in by_section.get(anchor, []):
            page.figure(pngs[t.name], t.caption, name=t.name)
            if anchor == "inventory":
                _inventory_tables(page, summary)
                _header_table(page, shotset)
        if anchor == "alignment":
            _shot_table(page, summary)
        if anchor == "speed":
            page.p(f"Solitary-wave width (number of particles above threshold in a frame, plus one, mean over "
                   f"frames): measured {_fmt(summary['wavelength_particles'], '.2f')}"
                   + (f", simulation {_fmt(sim['wavelength_particles'], '.2f')}" if sim else "") + " particles.")
        if not by_section.get(anchor) and anchor not in ("inventory", "alignment"):
            page.p("Not available for this data set (see the notes above).")

    page.section("setup", "Setup and provenance")
    page.h3("experiment.toml (as read)")
    page.pre(experiment.to_toml())
    items = getattr(processed, "items", None) or []
    first_ok = items[0].aligned if items else None          # one shot (``processed.shots`` builds them all)
    if first_ok is not None:
        page.h3(f"Processing log of the first ok shot ({first_ok.meta.source})")
        page.items(first_ok.meta.processing or ["(none logged)"])
    page.h3("Provenance")
    page.table(("key", "value"), [(k, v) for k, v in summary["provenance"].items()] +
               [("timings (s)", summary.get("timings_s", {}))])
    if fit is not None:                # ldvkit report --fit LAW (issue 18)
        from ..fit.page import report_section
        report_section(page, fit)
    return page.render()


def _ranges(values) -> str:
    values = sorted(int(v) for v in values)
    if not values:
        return "none"
    out, start, prev = [], values[0], values[0]
    for v in values[1:] + [None]:
        if v is not None and v == prev + 1:
            prev = v
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if v is not None:
            start = prev = v
    return ", ".join(out) + f" ({len(values)})"


def _inventory(page, summary, shotset):
    page.p(f"{summary['n_shots']} shots in the folder: {summary['n_ok']} ok and {summary['n_rejected']} rejected, "
           f"over particles {_ranges(summary['particles'])} and repetitions {_ranges(summary['repetitions'])}.")


def _inventory_tables(page, summary):
    bad = summary["bad_shots"]
    if bad:
        page.h3(f"Rejected shots ({len(bad)})")
        page.table(("file", "reason"), [(b["file"], b["reason"]) for b in bad])
    else:
        page.p("No shot was rejected.")
    if summary["missing"]:
        page.h3("Missing shots")
        page.table(("particle", "missing repetitions"),
                   [(m["particle"], ", ".join(map(str, m["repetitions"]))) for m in summary["missing"]])
    ign = summary["ignored_files"]
    page.h3(f"Ignored files ({len(ign)})")
    if ign:
        page.p("Files in the folder that were not read as shots (not in the manifest, or not a native shot file):")
        page.items(ign)
    else:
        page.p("None.")


def _header_table(page, shotset, max_values: int = 4):
    """File formats and the header keys of the shots read, with their distinct values."""
    shots = list(getattr(shotset, "shots", []))
    if not shots:
        return
    formats = {}
    keys: dict = {}
    for sh in shots:
        formats[sh.meta.format] = formats.get(sh.meta.format, 0) + 1
        for k, v in (sh.meta.header or {}).items():
            keys.setdefault(str(k), {}).setdefault(str(v), 0)
            keys[str(k)][str(v)] += 1
    inner = Page("")
    inner.table(("reader format", "shots"), sorted(((str(f), n) for f, n in formats.items()), key=lambda r: r[0]),
                numeric=(1,))
    rows = []
    for k in sorted(keys):
        vals = sorted(keys[k], key=lambda v: (-keys[k][v], v))
        shown = "; ".join(f"{v} ({keys[k][v]})" for v in vals[:max_values])
        if len(vals) > max_values:
            shown += f"; ... {len(vals)} distinct values"
        rows.append((k, sum(keys[k].values()), shown))
    if rows:
        inner.table(("header key", "shots", "values (shots)"), rows, numeric=(1,))
    page.details(f"File formats and header values of the {len(shots)} shots read (click to expand)", inner)


def _shot_table(page, summary):
    inner = Page("")
    rows, classes = [], []
    for s in summary["shots"]:
        flags = s.get("flags") or []
        rows.append((s["file"], s["particle"], s["repetition"], s["status"], s["reason"] or "",
                     _fmt(None if s["impact_time_s"] is None else s["impact_time_s"] * 1e6, ".2f"),
                     _fmt(s["striker_velocity_m_s"], ".4f"),
                     "; ".join(str(f) for f in flags) if isinstance(flags, list) else str(flags)))
        classes.append("rejected" if s["status"] != "ok" else "")
    inner.table(("file", "particle", "repetition", "status", "reason", "impact (us, file axis)", "striker v (m/s)",
                 "flags"), rows, row_classes=classes, numeric=(1, 2, 5, 6))
    page.details(f"All {len(rows)} shots (click to expand)", inner)
