"""``data.h5``: the arrays behind every figure and claim of ``ldvkit paper``.

Layout (SI units; time is the last axis; particles are 1-based numbers)::

    /                       attrs: format_version, ldvkit_version, quick, engine, settings (JSON), notes (JSON),
                            measured_source, measured_bundled (True: the synthetic sample_data)
    /cases/{AR1,R1,AR2,R2}  one numerical chain each (settings: n_beads, t_end_s, method, dt_s); attrs mass_ratio,
                            energy_error, speed_m_s
        energy/             window (attr), t_s, mean (E/E0), centre (particle), particle, E_particle   -> Fig. 4
        surface/            t_s, particles, v (m/s, n_p x n_t, time decimated)                        -> Fig. 2 a-c
        inset/              t_s, particles, v                                                          -> Fig. 2 insets
        freq/               f_hz, particles, P ((m/s)^2/Hz, n_p x n_f)                                 -> Fig. 3 a-c
        wavenumber/         t_s, k (rad/particle), P (n_k x n_t, mixed), t_wall_s (attr)               -> Fig. 3 d-f
        tail/               f_hz, f_mean_spectrum, f_peak_hz (attr), k, P_k_avg, t_avg_s               -> claims
    /measured/{case}        energy/{t_s, mean, std, n}, sim_energy/{t_s, E}, map/{t_s, particles, v},
                            triplet/{...}; attrs folder, n_shots, n_rejected, n_rep, window           -> Fig. 2 d-f, 4
    /aliasing/{pi_half,048pi}   n, mixed, heavy, k_*, P_*, peaks_*                                     -> Figs. S5, S6
    /striker/points/NN      striker_mass_ratio, n_pulses, lead_force_N, lead_speed_m_s, t_cut_s (attrs),
                            peak_forces_N                                                              -> Fig. S7 a
    /striker/surface        t_s, particles, v                                                          -> Fig. S7 b
    /width/analytic         mass_ratio, width; formula (attr)                                          -> Fig. S8
    /width/simulated/NN, /width/synthetic/NN   label, mass_ratio, width, std... (attrs), per_repetition
    /scan                   mass_ratio, kept_fraction; located (JSON attr)                             -> scan figure

Lists of dicts become numbered groups (``00``, ``01``, ...); dicts become groups; arrays become
datasets; scalars and strings become attributes; nested lists and dicts that are not arrays are
stored as JSON attributes.
"""
from __future__ import annotations

import json

import h5py
import numpy as np

from .._files import atomic_path

__all__ = ["write_data", "FORMAT_VERSION"]

FORMAT_VERSION = 1


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def _put(group, key, value):
    key = str(key)
    if isinstance(value, dict):
        g = group.create_group(key)
        for k, v in value.items():
            _put(g, k, v)
    elif isinstance(value, np.ndarray):
        if value.dtype == object:
            group.attrs[key] = json.dumps(_jsonable(value))
        else:
            group.create_dataset(key, data=value, compression="gzip" if value.size > 4096 else None)
    elif isinstance(value, (list, tuple)) and value and all(isinstance(v, dict) for v in value):
        g = group.create_group(key)
        for i, v in enumerate(value):
            _put(g, f"{i:02d}", v)
    elif isinstance(value, (list, tuple)):
        arr = np.asarray(value) if value else np.zeros(0)
        if arr.dtype.kind in "fiub":
            group.create_dataset(key, data=arr)
        else:
            group.attrs[key] = json.dumps(_jsonable(value))
    elif value is None:
        group.attrs[key] = "null"
    elif isinstance(value, (bool, np.bool_, int, float, np.integer, np.floating, str)):
        group.attrs[key] = value
    else:
        group.attrs[key] = json.dumps(_jsonable(value))


def write_data(path, results, meta):
    """Write ``results`` (see :func:`ldvkit.paper.run_paper`) to ``path`` atomically, in the layout above."""
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["ldvkit_version"] = meta["ldvkit_version"]
        f.attrs["quick"] = bool(meta["quick"])
        f.attrs["engine"] = meta["engine"]
        f.attrs["settings"] = json.dumps(_jsonable(meta["settings"]))
        f.attrs["notes"] = json.dumps(meta["notes"])
        f.attrs["measured_source"] = meta["measured_source"] or ""
        f.attrs["measured_bundled"] = bool(results.get("measured_bundled"))
        for key in ("cases", "measured", "aliasing", "striker", "width"):
            _put(f, key, results.get(key) or {})
        sc = results["scan"]
        g = f.create_group("scan")
        g.create_dataset("mass_ratio", data=np.asarray(sc["mass_ratio"], dtype=float))
        g.create_dataset("kept_fraction", data=np.asarray(sc["kept_fraction"], dtype=float))
        g.attrs["located"] = json.dumps(_jsonable(sc["located"]))
        g.attrs["particles"] = np.asarray(sc["particles"], dtype=int)
        g.attrs["window"] = int(sc["window"])
        g.attrs["n_beads"] = int(sc["n_beads"])
        g.attrs["engine"] = sc["engine"]
        g.attrs["failed"] = json.dumps(sc["failed"])
    return path
