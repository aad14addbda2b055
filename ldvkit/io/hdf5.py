"""HDF5 storage of SurfaceMaps (``stitched.h5``) and ShotSets, versioned, written atomically.

Layout (``format_version`` 1; every array SI, time the last axis)::

    /                 attrs: format_version, ldvkit_version, kind ("surface_map" | "shotset"), created_utc
    /map              attrs: format_version, ldvkit_version, v0_nominal, striker_mass_kg (absent if unknown),
                             stitching, provenance (JSON text)
        t                    (n_t,) s, t = 0 at the impact
        particles            (n_p,) 1-based
        v                    (n_rep, n_p, n_t) m/s, NaN where no ok shot
        positions_m, masses_kg, heavy (bool)      (n_p,)
        striker_velocity_m_s (n_rep, n_p) m/s, NaN where missing or unknown
        repetitions          (n_rep,)
        bead_beta            (n_p - 1,) N/m^1.5 (absent if unknown)
        chain/               (optional: the full sim.Chain) radii, masses; attrs E, nu, rho, wall_left,
                             wall_right, name
    /shotset          attrs: format_version, ldvkit_version, folder, experiment_toml, experiment_source,
                             ignored_files (JSON), errors (JSON), provenance (JSON)
        shots/000000 ...     one group per shot: dataset time (s); channels/<name> (attr unit);
                             attrs: the ShotMeta fields (absent when None), header (JSON),
                             processing (the processing log, one string per step), channel_order (JSON)

Writes go to a temporary file in the target's folder, then ``os.replace``: a crash never leaves a
half-written file in place of a good one.  A write onto a file the object was read from (its shot
files, ``experiment.toml``, the HDF5 file :func:`load_map` / :func:`load_shotset` read it from, recorded
as ``provenance["loaded_from"]`` / ``ShotSet.loaded_from``) is refused, compared by resolved path
(and ``os.path.samefile``); so is replacing an existing file that is not HDF5.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._h5map import (FORMAT_VERSION, _atomic_h5, _check_target, _check_version, _input_paths, _json,
                      _resolve, _root_attrs, _version, load_map, save_map)
from ..experiment import parse_experiment
from ..shot import Shot, ShotMeta, ShotSet, UnreadableFile

__all__ = ["FORMAT_VERSION", "save_map", "load_map", "save_shotset", "load_shotset"]

_META_SCALARS = ("particle", "repetition", "angle_deg", "scale_m_s_per_V", "striker_velocity_m_s", "ldv_channel",
                 "trigger_channel", "source", "format", "record", "case")


# ---------------------------------------------------------------------------------------------------
# ShotSet
# ---------------------------------------------------------------------------------------------------
def save_shotset(shotset_or_shots, path, *, provenance: dict | None = None) -> Path:
    """Write shots with their metadata and processing logs to ``path`` (group ``/shotset``), atomically.

    Parameters
    ----------
    shotset_or_shots : ShotSet, ldvkit.align.Processed or sequence of Shot
        A Processed writes its aligned ok shots (with the experiment and folder).
    path : str or Path
    provenance : dict, optional

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        When `path` is one of the input files, a folder or an existing non-HDF5 file.
    """
    obj = shotset_or_shots
    if isinstance(obj, ShotSet):
        shots, exp, folder = obj.shots, obj.experiment, obj.folder
        ignored, errors = obj.ignored_files, obj.errors
    elif hasattr(obj, "records") and hasattr(obj, "shots"):       # ldvkit.align.Processed
        shots, exp, folder = obj.shots, obj.experiment, obj.folder
        ignored = getattr(obj, "ignored_files", [])
        errors = [UnreadableFile(r.file, r.reason, r.particle, r.repetition, r.striker_velocity_m_s)
                  for r in obj.records if r.status != "ok"]
    else:
        shots, exp, folder, ignored, errors = list(obj), None, None, [], []
    target = _check_target(path, _input_paths(obj if isinstance(obj, ShotSet) or hasattr(obj, "records")
                                              else list(shots)))

    import h5py  # lazy: h5py (~0.2 s) only when a file is written or read (`import ldvkit.io` stays light)

    def write(f):
        _root_attrs(f, "shotset")
        g = f.create_group("shotset")
        g.attrs["format_version"] = FORMAT_VERSION
        g.attrs["ldvkit_version"] = _version()
        if folder is not None:
            g.attrs["folder"] = str(folder)
        if exp is not None:
            g.attrs["experiment_toml"] = exp.to_toml()
            if exp.source:
                g.attrs["experiment_source"] = str(exp.source)
        g.attrs["ignored_files"] = _json(list(ignored))
        g.attrs["errors"] = _json([_error_json(e) for e in errors])
        g.attrs["provenance"] = _json(provenance or {})
        sg = g.create_group("shots")
        width = max(6, len(str(len(shots))))
        for i, s in enumerate(shots):
            h = sg.create_group(f"{i:0{width}d}")
            h.create_dataset("time", data=s.time).attrs["units"] = "s"
            cg = h.create_group("channels")
            for name, data in s.channels.items():
                ds = cg.create_dataset(name, data=data)
                ds.attrs["unit"] = s.units.get(name, "")
            h.attrs["channel_order"] = _json(list(s.channels))
            for key in _META_SCALARS:
                val = getattr(s.meta, key)
                if val is not None:
                    h.attrs[key] = val
            h.attrs["header"] = _json(s.meta.header)
            h.attrs.create("processing", data=[str(x) for x in s.meta.processing], dtype=h5py.string_dtype(),
                           shape=(len(s.meta.processing),))

    return _atomic_h5(target, write)


def _experiment_from_toml(text: str, source):
    exp = parse_experiment(text, source="experiment.toml stored in HDF5")
    exp.source = source
    return exp


def load_shotset(path) -> ShotSet:
    """Read shots written by :func:`save_shotset`.

    Returns
    -------
    ShotSet
        Shots in the order written, with metadata, units and processing logs; the experiment
        rebuilt from its stored ``experiment.toml`` text.

    Raises
    ------
    ValueError
        For a file without ``/shotset``, without a format version, or of a newer format.
    """
    import h5py  # lazy: h5py (~0.2 s) only when a file is written or read (`import ldvkit.io` stays light)
    path = Path(path)
    with h5py.File(path, "r") as f:
        if "shotset" not in f:
            raise ValueError(f"{path}: no /shotset group (groups: {sorted(f.keys())}); not a saved ShotSet")
        _check_version(f, path, "shotset")
        g = f["shotset"]
        exp = None
        if "experiment_toml" in g.attrs:
            exp = _experiment_from_toml(_str(g.attrs["experiment_toml"]),
                                        _str(g.attrs["experiment_source"]) if "experiment_source" in g.attrs else None)
        shots = []
        sg = g["shots"] if "shots" in g else {}
        for key in sorted(sg.keys()):
            h = sg[key]
            order = json.loads(_str(h.attrs["channel_order"])) if "channel_order" in h.attrs else list(h["channels"])
            chans = {name: h["channels"][name][()] for name in order}
            units = {name: _str(h["channels"][name].attrs.get("unit", "V")) for name in order}
            kw = {}
            for k in _META_SCALARS:
                if k in h.attrs:
                    v = h.attrs[k]
                    if isinstance(v, (bytes, str)):
                        v = _str(v)
                    elif isinstance(v, np.integer):
                        v = int(v)
                    elif isinstance(v, np.floating):
                        v = float(v)
                    kw[k] = v
            meta = ShotMeta(**kw, header=json.loads(_str(h.attrs.get("header", "{}"))),
                            processing=[_str(x) for x in h.attrs.get("processing", [])])
            shots.append(Shot(h["time"][()], chans, units, meta))
        out = ShotSet(shots, exp, _str(g.attrs["folder"]) if "folder" in g.attrs else None,
                      json.loads(_str(g.attrs.get("ignored_files", "[]"))),
                      [_error_from_json(e) for e in json.loads(_str(g.attrs.get("errors", "[]")))])
    out.loaded_from = str(_resolve(path))     # save_shotset refuses to write back onto it
    return out


def _str(v) -> str:
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)


def _error_json(e):
    """An errors entry as JSON: [file, reason] or [file, reason, particle, repetition, v0] with identity."""
    e = UnreadableFile.of(e)
    if e.particle is None and e.repetition is None and e.striker_velocity_m_s is None:
        return [e.file, e.reason]
    return [e.file, e.reason, e.particle, e.repetition, e.striker_velocity_m_s]


def _error_from_json(item):
    return UnreadableFile(*item[:5])
