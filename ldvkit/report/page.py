"""The report page's content: sections, tables and figures, from the summary and the figure PNGs.

All text from data goes through :class:`ldvkit._html.Page`, which escapes it.
"""
from __future__ import annotations

import math
from pathlib import PurePath

import numpy as np

from .._html import Page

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


def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _pm(x, err, spec) -> str:
    """``"690.1 +- 2.3"`` (the error left out when unknown)."""
    if not _finite(x):
        return "n/a"
    if abs(float(x)) >= 1e3 and spec.endswith("f"):
        spec = ".4g"                  # (an absurd value, e.g. a wrong decoder scale: keep it readable)
    return f"{float(x):{spec}}" + (f" +- {float(err):{spec}}" if _finite(err) else "")


def _comparison_text(mc) -> str:
    """One line: arrival residual (measured - simulated) over the particles, and E_measured/E_model."""
    parts = []
    a = mc.get("arrival") or {}
    res = np.array([np.nan if r is None else r for r in a.get("residual_s", [])], dtype=float)
    sc = np.array([np.nan if r is None else r for r in a.get("scatter_s", [])], dtype=float)
    if np.isfinite(res).any():
        parts.append(f"arrival time measured - simulated {np.nanmin(res) * 1e6:+.2f} .. {np.nanmax(res) * 1e6:+.2f} us "
                     f"over particles {a['particle'][0]}..{a['particle'][-1]}"
                     + (f" (shot scatter {np.nanmedian(sc) * 1e6:.2f} us median)" if np.isfinite(sc).any() else ""))
    er = mc.get("energy_ratio") or []
    if er:
        parts.append("E_measured / E_model " + ", ".join(f"{_pm(r['ratio'], r['std'], '.3f')} at particle {r['particle']}"
                                                          for r in er))
    return "; ".join(parts) if parts else "n/a"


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


def _plural(n, word, plural=None) -> str:
    """``"1 file"``, ``"2 files"``."""
    return f"{n} {word if n == 1 else (plural or word + 's')}"


def _options_text(summary) -> str:
    """The options in words: what was done to the shots."""
    o = summary.get("options", {})
    parts = [f"Hertz-rescaled to {_fmt(summary.get('v0_nominal_m_s'), '.4g', 'm/s')}"
             + (" (v0 estimated from the trigger peaks where not stated)" if "estimated" in summary["stitching"] else "")
             if summary["stitching"].startswith("rescaled") else
             "stitched raw (not rescaled" + ("" if not o.get("rescale") else ": no shot's v0 known") + ")"]
    parts.append("impact by Hertz-onset fit" if o.get("method", "hertz") == "hertz" else
                 f"impact by {o.get('method')} crossing")
    parts.append("simulation compared" if o.get("compare_sim") else "no simulation shown")
    if isinstance(o.get("t_window"), list):
        parts.append("window chosen with --window")
    return ", ".join(parts)


def _title(summary, experiment):
    run = getattr(experiment, "run", None) or {}
    if run.get("title"):
        return str(run["title"])
    return PurePath(str(summary["provenance"]["source_folder"])).name or "shot folder"


def _attention(summary) -> list[str]:
    """What changes the physics, beside the checks: said at the top, in a visible box."""
    out = []
    o = summary.get("options", {})
    if summary["stitching"] == "raw" and o.get("rescale"):
        out.append("The map is stitched raw: no shot's striker velocity is known or could be estimated, so shots of "
                   "different v0 are stacked as recorded and each particle's energy is normalized by the nominal E0.")
    unknown = sum(1 for x in summary["shots"] if x["status"] == "ok" and "v0 unknown" in (x.get("flags") or []))
    if unknown:
        out.append(f"{_plural(unknown, 'ok shot')} with an unknown striker velocity (not rescaled).")
    est = [x for x in summary["shots"] if x["status"] == "ok" and x.get("v0_estimated_m_s") is not None]
    if est:
        out.append(f"{_plural(len(est), 'shot')} without a stated striker velocity: v0 estimated from the trigger peak "
                   f"(sensor-bead force ~ v0^(6/5)), anchored on the nominal; see the shot table.")
    for w in summary.get("warnings") or []:
        if "manifest says" in w or "in the file," in w:
            out.append(w)
    return out


def render_page(summary, tasks, pngs, experiment, shotset, smap, meas, sim_q, processed=None, fit=None) -> str:
    """The whole HTML document (a string)."""
    title = _title(summary, experiment)
    page = Page(f"ldvkit report: {title}")
    page.h1(f"LDV impact experiment report: {title}")
    run = getattr(experiment, "run", None) or {}
    said = [f"{k}: {run[k]}" for k in ("date", "operator", "sample") if run.get(k)]
    if said:
        page.p("; ".join(said), "meta")
    if run.get("notes"):
        page.p(run["notes"], "meta")
    page.p(f"{_options_text(summary)}. ldvkit {summary['ldvkit_version']}, created "
           f"{summary['provenance']['created_utc']}.", "meta")
    checks = summary.get("checks") or []
    for severity, heading in (("error", "The physics checks failed: these numbers are not to be trusted"),
                              ("warning", "Warnings")):
        lines = [f"{c['message']} [{c['code']}]" for c in checks if c["severity"] == severity]
        if lines:
            page.banner(severity, heading, lines)
    attention = _attention(summary)
    if attention:
        page.banner("warning", "What this report rests on", attention)

    # key numbers, each with its uncertainty and what it rests on
    # (an estimated v0 is said in the box above, not counted as a flag)
    n_flagged = sum(1 for s in summary["shots"] if s["status"] == "ok"
                    and any(not f.startswith("v0 estimated") for f in (s.get("flags") or [])))
    q = summary.get("energy_quoted")
    n_reps = len(summary["repetitions"])
    rows = [
        ("chain", _chain_text(experiment)),
        ("striker", f"{experiment.striker.diameter_mm:g} mm, nominal {experiment.striker.velocity_m_s:g} m/s, "
                    f"E0 = {_fmt(summary['E0_J'], '.4g', 'J')}"),
        ("shots", f"{summary['n_shots']} read: {summary['n_ok']} ok, {summary['n_rejected']} rejected; "
                  f"{_plural(len(summary['ignored_files']), 'file')} ignored"
                  + (f"; {_plural(n_flagged, 'ok shot')} flagged (see the shot table)" if n_flagged else "")),
        ("particles measured", _ranges(summary["particles"])),
        ("repetitions", _ranges(summary["repetitions"])),
        ("time window", _window_text(summary.get("time_window_s"))),
        ("leading-pulse energy E/E0", "n/a" if q is None else
         f"{_pm(q['mean'], q['std'], '.3f')} (n = {q['n']} of {n_reps} repetitions) at {q['t_s'] * 1e3:.3f} ms: the "
         f"last time every contributing repetition is there"),
        ("pulse speed", "n/a" if not _finite(summary["pulse_speed_m_s"]) else
         f"{_pm(summary['pulse_speed_m_s'], summary.get('pulse_speed_stderr_m_s'), '.1f')} m/s (fit of the arrival "
         f"times over the measured particles, standard error; the profile along the chain is in the speed figure)"),
        ("solitary-wave width", "n/a" if not _finite(summary["wavelength_particles"]) else
         f"{_pm(summary['wavelength_particles'], summary.get('wavelength_std_particles'), '.2f')} particles (mean "
         f"+- std over {summary.get('wavelength_frames', 0)} frames; {summary['width_rule']['measured']})"),
    ]
    sim = summary.get("simulation")
    if sim:
        ts, es = _last_finite(np.asarray(sim["energy"]["t_s"]), sim["energy"]["value"])
        rows += [("simulation", f"{sim['n_beads']} beads, no damping, nominal v0; pulse speed "
                                f"{_fmt(sim['pulse_speed_m_s'], '.1f', 'm/s')}, width "
                                f"{_fmt(sim['wavelength_particles'], '.2f', 'particles')} "
                                f"({summary['width_rule']['simulation']}), E/E0 "
                                + ("n/a" if es is None else f"{es:.3f} at {ts * 1e3:.3f} ms"))]
        mc = summary.get("model_comparison") or {}
        rows += [("measured vs model", _comparison_text(mc))]
    page.table(("quantity", "value"), rows)
    for n in summary["notes"]:
        if n.startswith("time window") or "one repetition only" in n:
            page.small(n)                 # trivia: the window rule is in the table, the model has one run
        else:
            page.note(n)
    if summary.get("warnings"):
        inner = Page("")
        inner.items(summary["warnings"])
        page.details(f"{_plural(len(summary['warnings']), 'warning')} while reading and processing (click to expand)",
                     inner)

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
    first_ok = items[0] if items else None          # its log without reading the file again (AlignedShot.processing)
    if first_ok is not None:
        page.h3(f"Processing log of the first ok shot ({first_ok.raw.meta.source})")
        page.items(first_ok.processing or ["(none logged)"])
    page.h3("Provenance")
    page.table(("key", "value"), [(k, v) for k, v in summary["provenance"].items()] +
               [("timings (s)", summary.get("timings_s", {}))])
    if fit is not None:                # ldvkit report --fit LAW (issue 18)
        from ..fit.page import report_section  # lazy: scipy.optimize (fit.engine) only with --fit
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
        page.h3(f"Rejected shots ({len(bad)}): recorded, and refused")
        groups = {}
        for b in bad:
            reason = str(b["reason"] or "rejected")
            head = "unreadable" if reason.startswith("unreadable") else reason.split(" (")[0].split(": ")[0]
            groups.setdefault(head, []).append(b)
        rows = [(head, len(bs), _ranges([b["particle"] for b in bs if b.get("particle") is not None]))
                for head, bs in sorted(groups.items(), key=lambda kv: -len(kv[1]))]
        page.table(("reason", "shots", "particles"), rows, numeric=(1,))
        inner = Page("")
        inner.table(("file", "reason"), [(b["file"], b["reason"]) for b in bad])
        page.details(f"every rejected shot with its reason ({len(bad)})", inner)
    else:
        page.p("No shot was rejected.")
    never = summary.get("unrecorded") or []
    if never:
        page.h3("Never recorded")
        page.p("Particle and repetition pairs of the inventory with no file at all (rejected shots are listed above, "
               "not here).")
        page.table(("particle", "repetitions never recorded"),
                   [(m["particle"], ", ".join(map(str, m["repetitions"]))) for m in never])
    exc = summary.get("excluded_shots") or []
    if exc:
        page.h3(f"Excluded shots ({len(exc)})")
        page.p("Marked exclude in shots.csv: not read, not counted as rejected.")
        page.table(("file", "particle", "repetition", "notes"),
                   [(x["file"], x["particle"], x["repetition"], x["notes"] or "") for x in exc], numeric=(1, 2))
    ign = summary["ignored_files"]
    why = summary.get("ignored_reasons") or {}
    page.h3(f"Ignored files ({len(ign)})")
    if ign:
        page.p("Files in the folder that were not read as shots (not in the manifest, or not a native shot file):")
        page.table(("file", "reason"), [(f, why.get(f, "")) for f in ign])
    else:
        page.p("None.")
    dup = summary.get("duplicate_files") or []
    if dup:
        page.h3(f"Identical copies read once ({len(dup)})")
        page.table(("dropped copy", "identical to (read)"), [(d["dropped"], d["kept"]) for d in dup])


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
                     "; ".join(str(f) for f in flags) if isinstance(flags, list) else str(flags),
                     s.get("notes") or ""))
        classes.append("rejected" if s["status"] != "ok" else "")
    inner.table(("file", "particle", "repetition", "status", "reason", "impact (us, file axis)", "striker v (m/s)",
                 "flags", "notes"), rows, row_classes=classes, numeric=(1, 2, 5, 6))
    page.details(f"All {len(rows)} shots (click to expand)", inner)
