"""Sweep outputs in OUT: ``sweep.csv``, ``sweep.json`` and ``runs.h5``, written atomically; and reading them back.

``sweep.csv``
    One row per finished point: the parameters (:data:`ldvkit.sweep.grid.PARAMETERS`), the metric
    columns, then ``status`` (``ok`` or ``failed``), ``error`` (empty when ok) and ``wall_s``. Floats are
    written with full precision (they read back bit for bit).
``sweep.json``
    ``grid``, ``settings`` (everything else that defines the sweep), ``command``, ``versions``,
    ``executor``, counts, ``complete``; ``metric_beads`` (``{column: [{"beads": [first, last], "points":
    [index, ...]}, ...]}``: the beads, 1-based, each metric column used at which points) and ``notes``
    (``{"index": {column: reason}}``: why an ok point's metric is NaN, e.g. a record too short for it).
``sweep.png``
    Each metric against each swept parameter (:func:`write_figure`), written by ``ldvkit sweep``.
``runs.h5``
    The arrays the metrics returned (at least ``peak_forces_N``, N), ragged: ``/row``, ``/params/<name>``,
    ``/status``, ``/arrays/<name>/{values,offsets,shapes,present}`` (:func:`write_runs`). Root attributes
    ``format_version``, ``ldvkit_version``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import defaults as _dflt
from .._files import atomic_path, atomic_write
from .._version import __version__
from .grid import PARAMETERS

__all__ = ["CSV_NAME", "JSON_NAME", "H5_NAME", "PNG_NAME", "FORMAT_VERSION", "write_csv", "write_json", "write_runs",
           "read_runs", "read_csv", "load", "param_key", "write_figure", "metric_columns"]

CSV_NAME = "sweep.csv"
JSON_NAME = "sweep.json"
H5_NAME = "runs.h5"
PNG_NAME = "sweep.png"
#: Version of the runs.h5 layout.
FORMAT_VERSION = 1


def write_csv(path, frame):
    """Write a DataFrame to `path` atomically (no index, full float precision)."""
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)
    return Path(path)


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def read_csv(path):
    """Read a ``sweep.csv`` (empty ``error`` cells stay empty strings; numbers read back bit for bit)."""
    import pandas as pd  # lazy: pandas (~0.3 s) not at import: a sweep's parent loads it while its pool computes

    frame = pd.read_csv(path, dtype={"status": str, "error": str},
                        keep_default_na=False, na_values=[""])
    if "error" in frame:
        frame["error"] = frame["error"].fillna("")
    for c in PARAMETERS:
        if c not in frame.columns:
            raise ValueError(f"{path}: column {c!r} missing; not an ldvkit sweep.csv")
    return frame


def write_json(path, data):
    """Write `data` as indented JSON atomically (NaN and inf become null)."""
    return atomic_write(path, json.dumps(_clean(data), indent=2) + "\n")


def write_runs(path, rows, arrays):
    """Write the per-point arrays to `path` (HDF5) atomically, in a ragged (CSR-like) layout.

    Layout: ``/row`` (n,) the points' grid rows; ``/params/<name>`` (n,) each parameter; ``/status`` (n,);
    for each array name ``/arrays/<name>/values`` (the points' arrays raveled and concatenated),
    ``/arrays/<name>/offsets`` (n + 1,) so point j's values are ``values[offsets[j]:offsets[j + 1]]``,
    ``/arrays/<name>/shapes`` (n, ndim) and ``/arrays/<name>/present`` (n,) bool. A few datasets whatever
    the number of points, so a checkpoint stays cheap.

    Parameters
    ----------
    rows : dict of {int: dict}
        Row index -> row (parameters and status).
    arrays : dict of {int: dict of {str: ndarray}}
        Row index -> arrays of that point.
    """
    import h5py  # lazy: h5py (~0.1 s) not at import: a sweep's parent loads it while its pool computes
    idx = sorted(rows)
    names = []
    for i in idx:
        names.extend(k for k in arrays.get(i, {}) if k not in names)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["ldvkit_version"] = __version__
        f.create_dataset("row", data=np.asarray(idx, dtype=np.int64))
        g = f.create_group("params")
        for name in PARAMETERS:
            g.create_dataset(name, data=np.asarray([rows[i][name] for i in idx]))
        f.create_dataset("status", data=[str(rows[i]["status"]) for i in idx], dtype=h5py.string_dtype())
        ga = f.create_group("arrays")
        for name in names:
            got = [arrays.get(i, {}).get(name) for i in idx]
            ndim = max(np.ndim(a) for a in got if a is not None)
            shapes = np.zeros((len(idx), ndim), dtype=np.int64)
            parts, off = [], [0]
            for j, a in enumerate(got):
                if a is not None:
                    a = np.asarray(a)
                    if a.ndim != ndim:
                        raise ValueError(f"array {name!r} has {a.ndim} dimensions at row {idx[j]}, {ndim} elsewhere")
                    shapes[j] = a.shape
                    parts.append(a.ravel())
                off.append(off[-1] + (a.size if a is not None else 0))
            h = ga.create_group(name)
            h.create_dataset("values", data=np.concatenate(parts) if parts else np.zeros(0))
            h.create_dataset("offsets", data=np.asarray(off, dtype=np.int64))
            h.create_dataset("shapes", data=shapes)
            h.create_dataset("present", data=np.array([a is not None for a in got], dtype=bool))
    return Path(path)


def _read_h5(path):
    """``(keys, arrays)``: parameter key per stored row and ``{row: {name: ndarray}}``."""
    import h5py  # lazy: as in write_runs

    with h5py.File(path, "r") as f:
        ver = int(f.attrs.get("format_version", 1))
        if ver > FORMAT_VERSION:
            raise ValueError(f"{path}: format_version {ver} is newer than this reader ({FORMAT_VERSION})")
        if "row" not in f or "params" not in f:
            raise ValueError(f"{path}: no /row or /params; not an ldvkit sweep runs.h5")
        rows = f["row"][()]
        params = {n: f["params"][n][()] for n in PARAMETERS}
        keys = {int(r): tuple(float(params[n][j]) for n in PARAMETERS) for j, r in enumerate(rows)}
        out = {int(r): {} for r in rows}
        for name, h in f.get("arrays", {}).items():
            vals, off, shp, pres = h["values"][()], h["offsets"][()], h["shapes"][()], h["present"][()]
            for j, r in enumerate(rows):
                if pres[j]:
                    out[int(r)][name] = vals[off[j]:off[j + 1]].reshape(shp[j])
    return keys, out


def read_runs(path):
    """Read ``runs.h5``: ``{grid row: {array name: ndarray}}`` (see :func:`write_runs` for the layout)."""
    return _read_h5(path)[1]


def load(out):
    """Read a sweep folder back: ``(frame, arrays, info)``.

    Parameters
    ----------
    out : str or os.PathLike
        The folder written by :func:`ldvkit.sweep.run` (``out=``) or ``ldvkit sweep -o``.

    Returns
    -------
    frame : pandas.DataFrame
        ``sweep.csv`` (``error`` empty strings kept as "").
    arrays : dict of {int: dict of {str: ndarray}}
        Row index (0-based, the row of `frame`) -> arrays from ``runs.h5`` (empty when it is absent).
    info : dict
        ``sweep.json``.
    """
    out = Path(out)
    csv = out / CSV_NAME
    if not csv.is_file():
        raise ValueError(f"{csv}: no sweep.csv (not a sweep folder, or nothing finished yet)")
    frame = read_csv(csv)
    info = json.loads((out / JSON_NAME).read_text(encoding="utf-8")) if (out / JSON_NAME).is_file() else {}
    h5 = out / H5_NAME
    arrays = read_runs(h5) if h5.is_file() else {}
    return frame, _by_row(frame, arrays, h5), info


def param_key(row):
    """The identity of a point: its parameter values as a tuple of floats."""
    return tuple(float(row[p]) for p in PARAMETERS)


def _by_row(frame, arrays, h5):
    if not arrays:
        return {}
    keys, _ = _read_h5(h5)
    row_of = {param_key(r): k for k, r in enumerate(frame[list(PARAMETERS)].to_dict("records"))}
    return {row_of[keys[i]]: a for i, a in arrays.items() if keys[i] in row_of}


# ---------------------------------------------------------------------------------------------------
# sweep.png
# ---------------------------------------------------------------------------------------------------
def metric_columns(frame) -> list:
    """The metric columns of a sweep frame: numeric, neither a parameter nor ``status``/``error``/``wall_s``."""
    skip = set(PARAMETERS) | {"status", "error", "wall_s"}
    return [c for c in frame.columns if c not in skip and np.issubdtype(frame[c].dtype, np.number)]


def write_figure(path, frame, *, swept=None, dpi=_dflt.SWEEP_DPI, max_lines=8):
    """Write ``sweep.png``: each metric (rows) against each swept parameter (columns), ok points only.

    Parameters
    ----------
    path : str or Path
        Written atomically.
    frame : pandas.DataFrame
        The sweep's rows (:func:`ldvkit.sweep.run`'s result or :func:`read_csv`).
    swept : sequence of str, optional
        The grid's parameter names (default: ``frame.attrs["info"]["grid"]``'s, as :func:`ldvkit.sweep.run`
        sets it, else every parameter column that varies). Parameters derived from a swept one (the light
        diameter of a mass-ratio sweep) are not drawn against.
    dpi : float
    max_lines : int
        With several swept parameters, each panel draws one line per combination of the others (at most
        this many, with a legend in the top panel); beyond it, points only.

    Returns
    -------
    Path or None
        None (nothing written) when no parameter varies or no metric has a finite ok value.
    """
    from .. import plot  # lazy: matplotlib (~0.5 s) only to draw (a finished sweep re-run draws nothing)

    ok = frame[frame["status"] == "ok"] if "status" in frame else frame
    if swept is None:
        swept = list((frame.attrs.get("info") or {}).get("grid") or []) or list(PARAMETERS)
    swept = [c for c in swept if c in ok and ok[c].nunique() > 1]
    metrics = [c for c in metric_columns(ok) if np.isfinite(ok[c].to_numpy(dtype=float)).any()]
    if not swept or not metrics:
        return None
    nr, nc = len(metrics), len(swept)
    fig = plot.new_figure(min(3.2 * nc, 12.0) + 0.6, min(2.2 * nr, 14.0) + 0.4, dpi=dpi)
    axes = fig.subplots(nr, nc, squeeze=False, sharex="col")
    for j, par in enumerate(swept):
        others = [c for c in swept if c != par]
        groups = list(ok.groupby(others, sort=True)) if others else [((), ok)]
        as_lines = len(groups) <= max_lines
        for i, met in enumerate(metrics):
            ax = axes[i, j]
            for key, g in groups:
                g = g.sort_values(par)
                key = key if isinstance(key, tuple) else (key,)
                label = ", ".join(f"{o}={k:g}" for o, k in zip(others, key)) or None
                ax.plot(g[par], g[met], "o-" if as_lines else "o", ms=3, lw=1.0, label=label)
            if i == nr - 1:
                unit = PARAMETERS[par][0]
                ax.set_xlabel(f"{par} ({unit})" if unit else par)
            if j == 0:
                ax.set_ylabel(met)
            if i == 0 and others and as_lines:
                ax.legend(loc="best", fontsize=7)
    n_failed = int((frame["status"] != "ok").sum()) if "status" in frame else 0
    fig.suptitle(f"sweep: {len(ok)} ok points" + (f", {n_failed} failed (not shown)" if n_failed else ""), fontsize=9)
    return atomic_write(path, plot.figure_png(fig))
