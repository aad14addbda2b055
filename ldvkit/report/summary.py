"""summary.json: the report's machine-readable contract (DESIGN.md, "ldvkit report FOLDER -o OUT").

:func:`build_summary` assembles the whole document; :func:`shot_entries` turns the alignment
records (one per input shot, unreadable files included, made once by :func:`ldvkit.align.process`)
into the ``shots`` list; :func:`json_safe` makes any nested result JSON-clean (numpy scalars and
arrays to Python, NaN and infinities to null) so the file is strict JSON.

Keys beyond DESIGN.md's contract
--------------------------------
``time_window_s``
    The common time grid the shots were aligned on and why: see :func:`time_window` (from
    ``Processed.window``: the span every ok shot's record covers by default, or the user's ``--window``).
``energy``
    Besides ``t_s, mean, std, n`` (DESIGN.md): ``window_particles`` (particles summed, 7 or 9) and
    ``particles`` (first, last particle the energy was computed on). **Repetition rule**: ``mean`` is
    defined where at least one repetition contributes (``n >= 1``); ``std`` (ddof=1) only where
    ``n >= 2`` and is null elsewhere: a time with ``n == 1`` carries the one repetition's value with
    ``std`` null, never a spread. The figure draws error bars only where ``n >= 2`` and the
    one-repetition stretches as a separate dotted line without bars. When ``n == 0`` at every time
    (a particle of the window missing in every repetition) a note says so.
``stitching``
    ``"rescaled"``, ``"rescaled (estimated v0)"`` (some shots' v0 estimated from their trigger peaks,
    :mod:`ldvkit.align.v0`) or ``"raw"``: the stitching actually done, from the stitched map's provenance
    (``"raw"`` when no shot could be rescaled, e.g. no striker velocity known).
``missing``, ``unrecorded``
    ``[{particle, repetitions}]``: repetitions without an ok shot (rejected or unreadable ones
    included), and those never recorded at all (no file; an unreadable file of known identity is
    recorded), over the measured particle range (``Processed.missing`` / ``Processed.unrecorded``).
``ignored_reasons``, ``excluded_shots``, ``duplicate_files``
    ``{file: reason}`` for every entry of ``ignored_files``; ``[{file, particle, repetition, notes}]``
    of the manifest rows marked ``exclude`` (not read, not rejected); ``[{kept, dropped}]`` of the
    byte-identical files read once (``ShotSet.ignored_reasons``, ``excluded``, ``duplicate_files``).
``n_ok``, ``n_rejected``, ``v0_nominal_m_s``, ``E0_J``, ``options``, ``provenance``,
``notes``, ``warnings``, ``timings_s``, ``simulation``
    See :func:`build_summary`.
"""
from __future__ import annotations

import math

import numpy as np

from .._files import json_safe, write_json     # (moved down: ldvkit fit writes fit.json with them too)
from .._stats import grid_step
from ..analysis import quote_energy
from ..records import _int, _num

__all__ = ["SHOT_KEYS", "shot_entries", "build_summary", "time_window", "stitching_done", "json_safe",
           "write_json"]

#: Keys of each ``shots`` entry, in order.
SHOT_KEYS = ("file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s")


def shot_entries(records, errors=()) -> list[dict]:
    """The ``shots`` list: one entry per alignment record, in record order.

    Parameters
    ----------
    records : list of ShotRecord or dict
        ``ldvkit.align.process(...).records``: one per input shot, unreadable files included (with
        the manifest's particle, repetition and striker velocity when it names them). A record with
        ``to_json()`` (:class:`ldvkit.records.ShotRecord`) is taken as it says; a dict needs keys
        ``file, particle, repetition, status, reason, impact_time_s, striker_velocity_m_s`` (extra
        keys such as ``flags`` are kept).
    errors : list of (file, reason), optional
        Only for records that do not include the unreadable files: each becomes a rejected entry of
        unknown particle/repetition. :func:`ldvkit.align.process` already lists them, so the report
        passes none.

    Returns
    -------
    list of dict
    """
    out = []
    for r in records:
        if hasattr(r, "to_json"):
            r = r.to_json()
        status = str(r.get("status", "rejected"))
        if status not in ("ok", "rejected"):
            raise ValueError(f"record for {r.get('file')!r} has status {status!r}; expected 'ok' or 'rejected'")
        e = {"file": None if r.get("file") is None else str(r.get("file")),
             "particle": _int(r.get("particle")), "repetition": _int(r.get("repetition")),
             "status": status,
             "reason": None if status == "ok" else str(r.get("reason") or "rejected (no reason given)"),
             "impact_time_s": _num(r.get("impact_time_s")),
             "striker_velocity_m_s": _num(r.get("striker_velocity_m_s"))}
        for k, v in r.items():
            if k not in e:
                e[k] = json_safe(v)
        out.append(e)
    for item in errors:
        file, reason = item[0], item[1]
        out.append({"file": str(file), "particle": None, "repetition": None, "status": "rejected",
                    "reason": f"unreadable: {reason}", "impact_time_s": None, "striker_velocity_m_s": None})
    return out


def stitching_done(smap) -> str:
    """``"rescaled"`` or ``"raw"``: the stitching the map's provenance says was done.

    The stitched map records it (``provenance["stitching"]``, set by :func:`ldvkit.stitch.stitch`:
    ``"raw"`` when no shot could be rescaled); a map without that entry falls back on
    ``smap.stitching``.
    """
    done = (getattr(smap, "provenance", None) or {}).get("stitching")
    return str(done) if done in ("rescaled", "raw", "rescaled (estimated v0)") else str(smap.stitching)


def time_window(processed, requested=None) -> dict:
    """The ``time_window_s`` entry: the common time grid `processed` was aligned on, and why.

    Parameters
    ----------
    processed : ldvkit.align.Processed
    requested : (float, float) or None, s
        The window the user asked for (``--window``), if any.

    Returns
    -------
    dict
        ``start``, ``stop`` (first and last grid time, s after the impact), ``step`` (s), ``rule``
        (``"explicit"``, ``"records"``, ``"auto"`` or ``"records (fallback)"``), ``reason`` (one sentence:
        which window and why, from ``Processed.window``), ``median_span_s``, ``short_rejected`` and
        ``short_flagged`` (files whose record is much shorter than the others').
    """
    t = np.asarray(processed.t, dtype=float)
    out = {"start": float(t[0]) if t.size else None, "stop": float(t[-1]) if t.size else None,
           "step": grid_step(t), "rule": None, "reason": None, "median_span_s": None,
           "short_rejected": [], "short_flagged": []}
    w = getattr(processed, "window", None)
    if w is not None:
        out.update(rule=w.rule, reason=w.note, median_span_s=w.median_span_s,
                   short_rejected=list(w.short_rejected), short_flagged=list(w.short_flagged))
    elif isinstance(requested, tuple):
        out.update(rule="explicit", reason=f"chosen explicitly ({requested[0]:.6g}..{requested[1]:.6g} s after "
                                            f"the impact)")
    else:
        opts = dict(getattr(processed, "options", {}) or {})
        out.update(rule="auto", reason=("no record covers the default window: the largest window every ok "
                                        "shot covers") if opts.get("window_fallback") else "the default window")
    return out


#: The width's threshold rule on each side (the noise floor applies to measured maps only).
WIDTH_RULE = {"measured": "particles above max(0.1 % of the peak velocity, 3 noise sigma), plus one",
              "simulation": "particles above 0.1 % of the peak velocity (no noise), plus one"}


def headline(meas, sim_q=None, smap=None) -> dict:
    """The headline numbers with their uncertainties, and the measured-vs-model comparison (additive
    summary.json keys; the contract keys keep their meaning).

    ``pulse_speed_stderr_m_s``
        Standard error of the fitted speed (of ``pulse_speed_m_s``).
    ``wavelength_std_particles``, ``wavelength_frames``, ``width_rule``
        Spread (ddof=1) of the width over the frames counted, their number, and the threshold rule of each side.
    ``energy_quoted``
        ``{t_s, mean, std, n, min_n}``: E/E0 at the last time where every repetition contributes (at least 2
        when there are 2; :func:`ldvkit.analysis.quote_energy`), or null.
    ``model_comparison`` (with a simulation)
        ``arrival``: ``{particle, residual_s, scatter_s}``, the leading pulse's measured arrival minus the
        simulated one per particle and the shot-to-shot scatter of the measured arrival (std over repetitions);
        ``energy_ratio``: ``[{particle, t_s, ratio, std}]``, E_measured / E_model when the leading pulse is
        centred on a few particles (quarters of the energy's range), ``std`` from the repetitions' spread.
    """
    e = meas.energy
    q = quote_energy(e["t_s"], e["mean"], e["std"], e["n"], min_n=_quote_n(e["n"]))
    out = {"pulse_speed_stderr_m_s": meas.pulse_speed_stderr_m_s,
           "wavelength_std_particles": meas.wavelength_std_particles,
           "wavelength_frames": meas.wavelength_frames, "width_rule": dict(WIDTH_RULE),
           "energy_quoted": None if q is None else {"t_s": q.t_s, "mean": q.mean, "std": q.std, "n": q.n,
                                                    "min_n": q.min_n}}
    if sim_q is not None:
        out["model_comparison"] = _model_comparison(meas, sim_q)
    return out


def _quote_n(n):
    """Repetitions a quoted E/E0 must rest on: all that contribute anywhere (at least 2 when there are 2)."""
    n = np.asarray(n, dtype=int)
    return int(n.max()) if n.size else 0


def _model_comparison(meas, sim_q) -> dict:
    lp, sp = meas.leading_pulse, sim_q.leading_pulse
    pm = np.asarray(lp["particle"], dtype=int)
    sim_t = dict(zip(np.asarray(sp["particle"], dtype=int).tolist(), np.asarray(sp["arrival_s"], float).tolist()))
    res = [float(a) - sim_t.get(int(p), math.nan) for p, a in zip(pm, np.asarray(lp["arrival_s"], float))]
    arrival = {"particle": pm.tolist(), "residual_s": res,
               "scatter_s": np.asarray(lp.get("arrival_std_s", np.full(pm.size, np.nan)), float).tolist()}
    ratios = []
    e, es = meas.energy, sim_q.energy
    centre = np.asarray(e.get("centre", []), dtype=float)
    if centre.size and np.isfinite(centre).any():
        lo, hi = np.nanmin(centre), np.nanmax(centre)
        for frac in (0.25, 0.5, 0.75, 1.0):
            p = int(round(lo + frac * (hi - lo)))
            idx = np.flatnonzero(centre >= p)
            if idx.size == 0:
                continue
            i = int(idx[0])
            model = float(np.asarray(es["mean"], float)[i]) if i < np.size(es["mean"]) else math.nan
            m, sd = float(np.asarray(e["mean"], float)[i]), float(np.asarray(e["std"], float)[i])
            if math.isfinite(model) and model > 0 and math.isfinite(m):
                ratios.append({"particle": p, "t_s": float(np.asarray(e["t_s"])[i]), "ratio": m / model,
                               "std": sd / model if math.isfinite(sd) else None})
    return {"arrival": arrival, "energy_ratio": ratios}


def build_summary(*, version, shotset, processed, entries, smap, meas, sim_map=None, sim_q=None, options,
                  notes, provenance, window=None) -> dict:
    """The summary.json document (before ``warnings`` and ``timings_s``, which the build adds).

    Parameters
    ----------
    version : str
        ldvkit version.
    shotset : ShotSet
        What was read (its ``ignored_files``).
    processed : ldvkit.align.Processed
        Alignment result: ``missing`` and the time window.
    entries : list of dict
        :func:`shot_entries` of the records.
    smap : SurfaceMap
        The stitched map.
    meas, sim_q : ldvkit.report.quantities.Quantities
        The analysis of the measured map and of the simulation (None without one).
    sim_map : SurfaceMap, optional
        The simulation on the measured grid.
    options, provenance : dict
    notes : list of str
    window : dict, optional
        :func:`time_window` (default: computed from `processed`).

    Returns
    -------
    dict
    """
    ok_particles = sorted({e["particle"] for e in entries if e["status"] == "ok" and e["particle"] is not None})
    reps = sorted({e["repetition"] for e in entries if e["repetition"] is not None})
    missing = getattr(processed, "missing", {}) or {}
    s = {
        "ldvkit_version": version,
        "n_shots": len(entries),
        "shots": entries,
        "bad_shots": [{k: e.get(k) for k in ("file", "reason", "particle", "repetition", "striker_velocity_m_s")}
                      for e in entries if e["status"] == "rejected"],
        "ignored_files": [str(f) for f in shotset.ignored_files],
        "ignored_reasons": {str(f): str(r) for f, r in getattr(shotset, "ignored_reasons", {}).items()},
        "excluded_shots": [{"file": str(x[0]), "particle": _int(x[1]), "repetition": _int(x[2]),
                            "notes": None if x[3] is None else str(x[3])} for x in getattr(shotset, "excluded", [])],
        "duplicate_files": [{"kept": str(k), "dropped": str(d)} for k, d in getattr(shotset, "duplicate_files", [])],
        "particles": ok_particles,
        "repetitions": reps,
        "stitching": stitching_done(smap),
        "time_window_s": window if window is not None else time_window(processed),
        "energy": {"t_s": smap.t, "mean": meas.energy["mean"], "std": meas.energy["std"],
                   "n": meas.energy["n"], "window_particles": meas.energy.get("window"),
                   "particles": meas.runs.get("energy")},
        "pulse_speed_m_s": meas.pulse_speed_m_s,
        "pulse_speed_profile": meas.pulse_speed_profile,
        "wavelength_particles": meas.wavelength_particles,
        "n_ok": sum(e["status"] == "ok" for e in entries),
        "n_rejected": sum(e["status"] == "rejected" for e in entries),
        "missing": [{"particle": int(p), "repetitions": [int(r) for r in rs]}
                    for p, rs in sorted(dict(missing).items())],
        "unrecorded": [{"particle": int(p), "repetitions": [int(r) for r in rs]}
                       for p, rs in sorted(dict(getattr(processed, "unrecorded", missing) or {}).items())],
        "v0_nominal_m_s": smap.v0_nominal,
        "E0_J": smap.E0_J,
        "options": options,
        "provenance": provenance,
        "notes": list(notes),
    }
    s.update(headline(meas, sim_q, smap))
    ratios = (s.get("model_comparison") or {}).get("energy_ratio") or []
    if ratios:
        r = ratios[-1]
        below = 1.0 - r["ratio"]
        sd = f" +- {r['std']:.3f}" if r.get("std") is not None else ""
        s["notes"].append(
            f"measured vs the lossless model: the leading-pulse energy is {r['ratio']:.3f}{sd} of the model's when the "
            f"pulse is centred on particle {r['particle']} ({100 * below:+.1f} % "
            + ("below: what the chain dissipates, which the model leaves out; `ldvkit fit` measures it)"
               if below > 0 else "above)"))
    if sim_q is not None:
        s["simulation"] = {
            "energy": {"t_s": sim_map.t, "value": sim_q.energy["mean"]},
            "pulse_speed_m_s": sim_q.pulse_speed_m_s,
            "pulse_speed_profile": sim_q.pulse_speed_profile,
            "wavelength_particles": sim_q.wavelength_particles,
            "n_beads": int(sim_map.chain.n_beads) if sim_map.chain is not None else int(sim_map.n_p),
        }
    return s
