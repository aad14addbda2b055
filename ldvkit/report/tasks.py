"""The report's figures as tasks: what each figure shows (its data, picked from the map and the
analysis) and its caption, in page order.

:func:`early_tasks` need only the shot records and the map (inventory, alignment, overlay);
:func:`late_tasks` the analysis and the simulation. Each is a :class:`~ldvkit.report.figures.FigureTask`
that :func:`ldvkit.report.figures.render_all` turns into PNG bytes.
"""
from __future__ import annotations

import numpy as np

from .._stats import nan_stats
from ..analysis import nesterenko_speed
from ..plot import STATUS_CODES
from .figures import FigureTask
from .quantities import pick_overlay_particles, pick_triplet

__all__ = ["early_tasks", "late_tasks", "trim_spectra"]


def _peak_time(t, v):
    if not np.any(np.isfinite(v)):
        return np.nan
    return float(t[int(np.nanargmax(v))])


def early_tasks(entries, smap):
    """The figures that need only the shots and the map (inventory, alignment), in page order."""
    F = FigureTask
    tasks = []
    # inventory grid
    parts = sorted({e["particle"] for e in entries if e["particle"] is not None})
    reps = sorted({e["repetition"] for e in entries if e["repetition"] is not None})
    if parts and reps:
        grid = np.zeros((len(reps), len(parts)), dtype=int)
        for e in entries:
            if e["particle"] is None or e["repetition"] is None:
                continue
            i, j = reps.index(e["repetition"]), parts.index(e["particle"])
            code = STATUS_CODES[e["status"]]
            grid[i, j] = max(grid[i, j], code) if grid[i, j] != STATUS_CODES["ok"] else grid[i, j]
        tasks.append(F("inventory", "inventory", {"particles": parts, "repetitions": reps, "status": grid},
                       "Shots read, by particle and repetition: ok (green), rejected (red, reasons in the table "
                       "below), missing (grey).", "inventory"))
    # alignment
    rows = [e for e in entries if e["particle"] is not None]
    nan = float("nan")
    tasks.append(F("alignment", "alignment", {
        "particle": np.array([e["particle"] for e in rows], float),
        "repetition": np.array([e["repetition"] or 0 for e in rows], float),
        "impact_time_s": np.array([nan if e["impact_time_s"] is None else e["impact_time_s"] for e in rows]),
        "striker_velocity_m_s": np.array([nan if e["striker_velocity_m_s"] is None else e["striker_velocity_m_s"]
                                          for e in rows]),
        "ok": np.array([e["status"] == "ok" for e in rows], bool),
        "nominal": smap.v0_nominal},
        "Left: impact moment found on each shot's own time axis (the offset removed in alignment; the "
        "trigger instant is t = 0). Right: striker velocity of each shot; the dotted line is the nominal "
        "velocity the map is rescaled to.", "alignment"))
    ov = pick_overlay_particles(smap)
    if ov:
        tws = [_pulse_window(smap, [p], before=0.1e-3, after=0.25e-3) for p in ov]
        tasks.append(F("overlay", "overlay", {"smap": smap.select(particles=ov), "particles": ov, "t_windows": tws},
                       "Aligned velocity traces of every repetition (t = 0 at impact) for particles "
                       f"{', '.join(map(str, ov))} (top; dashed: their mean), and each repetition minus the mean "
                       "(bottom). Good alignment puts the repetitions on top of each other at the leading pulse; "
                       "a timing error leaves a residual shaped like the pulse's derivative.", "alignment"))
    return tasks


def late_tasks(smap, meas, sim_map, sim_q, fit=None):
    """The figures of the analysis and the simulation, in page order."""
    F = FigureTask
    tasks = []
    tasks.append(F("surface_map", "surface", {"smap": smap, "sim_map": sim_map},
                   "Surface map: particle velocity (colour) versus particle number and time after impact"
                   + ("; measured (left) and simulated for the described chain (right), same colour scale."
                      if sim_map is not None else ".") + " Grey: no data.", "surface"))
    # frequency maps
    panels = []
    for label, q in (("measured", meas), ("simulation", sim_q)):
        if q is not None and q.frequency is not None:
            fr = q.frequency
            panels.append({"x": fr["particles"], "y": fr["f_hz"] / 1e3, "z": fr["power"],
                           "xlabel": "particle number", "ylabel": "frequency (kHz)", "title": label,
                           "ylim": (0.0, _f_top(meas.frequency if meas.frequency is not None else fr) / 1e3)})
    if panels:
        span = float(smap.t[-1] - smap.t[0]) if smap.t.size > 1 else float("nan")
        top = panels[0]["ylim"][1]
        tasks.append(F("frequency_map", "spectra", {"panels": panels, "ncols": len(panels)},
                       "Frequency spectrum of each particle's velocity (power spectral density in dB relative to the maximum)"
                       + (": measured (left), simulation (right)." if len(panels) > 1 else ".")
                       + f" Resolution 1/T = {1.0 / span:.0f} Hz for the {span * 1e3:.3g} ms window; the axis stops at "
                         f"{top:.4g} kHz, below which 99.9 % of the power lies.", "frequency"))
    # wavenumber maps
    panels = []
    for label, q in (("measured", meas), ("simulation", sim_q)):
        if q is None:
            continue
        for mode in ("mixed", "heavy", "light"):
            wk = q.wavenumber.get(mode)
            if wk is None:
                continue
            panels.append({"x": wk["t_s"] * 1e3, "y": wk["k"], "z": wk["power"], "xlabel": "time (ms)",
                           "ylabel": "wavenumber (rad/particle)", "title": f"{label}: {mode}", "yticks_pi": True,
                           "dynamic_range_db": 40.0,
                           "ylim": (0.0, np.pi)})
    if panels:
        per_row = len(meas.wavenumber) or 1
        sep = per_row > 1
        order = ((" Top: measured; bottom: simulation." if sep else " Left: measured; right: simulation.")
                 if sim_q is not None and sim_q.wavenumber else "")
        tasks.append(F("wavenumber_map", "spectra", {"panels": panels, "ncols": per_row if sep else len(panels)},
                       "Spatial wavenumber power spectrum of the particles' velocities at each time (dB relative to the "
                       "maximum; wavenumber in rad per particle, 0 to pi; Hann window along the chain, zero-padded 4x; "
                       + _k_resolution(meas) + "): "
                       + ("all particles mixed, then heavy and light particles separated (each sub-lattice has "
                          "twice the spacing, so its spectrum is symmetric about pi/2)." if sep else
                          "all particles.") + order, "wavenumber"))
    # energy
    e = meas.energy
    kw = {"t": e["t_s"], "mean": e["mean"], "std": e["std"], "n": e["n"]}
    if sim_q is not None:
        kw.update(sim_t=sim_q.energy["t_s"], sim_energy=sim_q.energy["mean"])
    if fit is not None:            # ldvkit report --fit LAW: {"label", "map", "energy_t_s", "energy"}
        kw.update(fit_t=fit["energy_t_s"], fit_energy=fit["energy"], fit_label=fit["label"])
    tasks.append(F("energy", "energy", kw,
                   "Energy carried by the leading pulse (sum over the "
                   + (f"{e['window']} " if e.get("window") else "") +
                   "particles centred on the front-most velocity peak; it stops when the window reaches the last "
                   "particle) normalized by the nominal impact energy E0 = M0 v0^2 / 2; error bars: one standard "
                   "deviation over repetitions, drawn only where at least two repetitions contribute (a time "
                   "resting on one repetition is a dotted line without a bar)" + ("; solid line: simulation." if sim_q is not None else "."),
                   "energy"))
    prof = meas.pulse_speed_profile
    if len(prof["particle"]):
        kw = {"particle": prof["particle"], "speed_m_s": prof["speed_m_s"], "fitted": meas.pulse_speed_m_s}
        if sim_q is not None:
            kw.update(sim_particle=sim_q.pulse_speed_profile["particle"],
                      sim_speed_m_s=sim_q.pulse_speed_profile["speed_m_s"], sim_fitted=sim_q.pulse_speed_m_s)
        law = _nesterenko_profile(smap, meas)
        if law is not None:
            kw.update(law_particle=law[0], law_speed_m_s=law[1])
        tasks.append(F("pulse_speed", "speed", kw,
                       "Leading-pulse speed between neighbouring measured particles (local fit over 3), and the speed "
                       "fitted over all of them"
                       + ("; solid: the simulation of this chain" if sim_q is not None else "")
                       + ("; dotted: Nesterenko's solitary-wave speed for a homogeneous chain of the heavy beads at each "
                          "particle's measured peak contact force (for a diatomic chain a long-wavelength approximation; the "
                          "simulation is the exact reference)" if law is not None else "")
                       + ".", "speed"))
    first = pick_triplet(smap)
    if first is not None:
        trip = [first, first + 1, first + 2]
        tw = _pulse_window(smap, trip)
        kw = {"smap": smap.select(particles=trip), "first": first, "t_window": tw,
              "sim_map": None if sim_map is None else sim_map.select(particles=trip)}
        if fit is not None:
            kw.update(fit_map=fit["map"].select(particles=trip), fit_label=fit["label"])
        tasks.append(F("traces_hlh", "triplet", kw,
                       f"Velocity of three successive particles {first}, {first + 1}, {first + 2}: measured (mean over "
                       "repetitions, dashed red, band one standard deviation)"
                       + (" and numerical (solid; blue heavy, green light)." if sim_map is not None else "."),
                       "traces"))
    return tasks


#: Rows a spectrum keeps beyond its figure's upper limit (:func:`trim_spectra`): the figure draws one
#: row past the limit; the others keep that row's cell edges what they were.
_SPARE_ROWS = 3


def trim_spectra(meas, sim_q=None):
    """Drop, in place, the rows of the spectra (``Quantities.frequency`` and ``.wavenumber``) that no figure
    shows: frequencies above the frequency map's upper limit (:func:`_f_top`, kept as ``f_top_hz``) and
    wavenumbers above pi (the mixed map spans 0..2 pi, its mirror image; the figures show 0..pi).

    The rows kept reach past the figure's limit and include the row of the maximum (the dB reference),
    so every figure is drawn exactly as from the whole spectra; on a long record at a high sample rate
    the frequency map shows a few percent of its rows, and the rest is most of what the analysis keeps
    in memory (issue 9, scale).  Call it after the figures' limits are known (both sides analysed).
    """
    src = meas.frequency if meas is not None and meas.frequency is not None else \
        (sim_q.frequency if sim_q is not None else None)
    top = None if src is None else _f_top(src)
    for q in (meas, sim_q):
        if q is None:
            continue
        if q.frequency is not None:
            q.frequency["f_top_hz"] = top
            _keep_rows(q.frequency, "f_hz", top)
        for wk in q.wavenumber.values():
            _keep_rows(wk, "k", np.pi)


def _keep_rows(d, key, y_top):
    """``d[key]`` (increasing) and the rows of ``d["power"]`` up to ``y_top`` plus :data:`_SPARE_ROWS`, and
    up to the row of the maximum, as compact copies (the whole arrays are released)."""
    y, P = np.asarray(d[key]), np.asarray(d["power"])
    last = int(np.searchsorted(y, y_top, side="right")) + _SPARE_ROWS
    if np.any(np.isfinite(P)):
        last = max(last, int(np.unravel_index(np.nanargmax(P), P.shape)[0]) + 1)
    if last < y.size:
        d[key], d["power"] = y[:last].copy(), np.ascontiguousarray(P[:last])


def _nesterenko_profile(smap, meas):
    """(particles, Nesterenko speed in m/s at each particle's measured peak force), or None without a chain."""
    chain = getattr(smap, "chain", None)
    lp = meas.leading_pulse if meas is not None else None
    if chain is None or not lp or "peak_force_N" not in lp or not len(lp["particle"]):
        return None
    F = np.asarray(lp["peak_force_N"], dtype=float)
    ok = np.isfinite(F) & (F > 0)
    if not ok.any():
        return None
    V = np.full(F.shape, np.nan)
    V[ok] = nesterenko_speed(F[ok], 2.0 * float(np.max(chain.radii)), chain.material)
    return np.asarray(lp["particle"]), V


def _k_resolution(meas) -> str:
    """The wavenumber maps' resolution, and why their axis stops at pi, for the caption."""
    run = (meas.runs or {}).get("spectra") if meas is not None else None
    if not run:
        return "the axis stops at pi, the Nyquist wavenumber of one particle spacing"
    n = int(run[1]) - int(run[0]) + 1
    return (f"resolution 2 pi / {n} = {2 * np.pi / n:.3g} rad/particle over particles {run[0]}-{run[1]} (twice that "
            f"on a sub-lattice); the axis stops at pi, the Nyquist wavenumber of one particle spacing: beyond it the "
            f"mixed map mirrors itself")


def _f_top(fr, fraction=0.999, floor_hz=20e3):
    """Frequency below which ``fraction`` of the power lies (at least ``floor_hz``), Hz (``fr["f_top_hz"]``
    once :func:`trim_spectra` has cut the spectrum above it)."""
    if fr.get("f_top_hz") is not None:
        return float(fr["f_top_hz"])
    P = np.nansum(np.nan_to_num(fr["power"]), axis=1)
    c = np.cumsum(P)
    if c[-1] <= 0:
        return float(fr["f_hz"][-1])
    f = float(fr["f_hz"][min(int(np.searchsorted(c, fraction * c[-1])), c.size - 1)])
    return min(float(fr["f_hz"][-1]), max(floor_hz, 1.2 * f))


def _pulse_window(smap, particles, before=0.15e-3, after=0.35e-3):
    """A time window around the leading pulse passing ``particles``: ``before`` (s) the first
    peak to ``after`` the last, within the map.

    Memory: the mean over repetitions is taken of those particles' traces only (n_rep x n_t each),
    never of the whole map."""
    peaks = []
    for p in particles:
        i = np.flatnonzero(smap.particles == p)
        if i.size:
            peaks.append(_peak_time(smap.t, nan_stats(smap.v[:, i[0]], axis=0)[0]))
    peaks = [p for p in peaks if np.isfinite(p)]
    if not peaks:
        return None
    lo = max(float(smap.t[0]), min(peaks) - before)
    hi = min(float(smap.t[-1]), max(peaks) + after)
    return (lo, hi) if hi > lo else None


