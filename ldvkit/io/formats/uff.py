"""Universal File Format (UFF) dataset 58 time records (Polytec PSV/VibSoft, LMS, ...), via pyuff; Polytec refusals.

A UFF file is a sequence of datasets, each framed by ``-1`` lines; dataset 58 (``58`` ascii, ``58b``
binary) holds one function of one measured point and direction.  ldvkit reads the *time responses*
(function type 1) and groups them by measured point: one record per point (``rsp_node``), holding
that point's channels (the vibrometer channel and any reference channels exported with it, e.g. the
piezo trigger), each in the unit the file states.  Spectra, FRFs, PSDs and the other function types
are refused, as are Polytec's own ``.svd``/``.pvd`` files (readable only through Polytec's software).
"""
from __future__ import annotations

import re

import numpy as np

from ...shot import Shot
from .._common import ShotReadError
from ._util import time_factor

__all__ = ["sniff", "read_uff58", "sniff_polytec", "read_polytec", "FUNC_TYPES"]

#: UFF58 function types (record 6, field 1), by code.
FUNC_TYPES = {0: "general or unknown", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
              4: "frequency response function", 5: "transmissibility", 6: "coherence", 7: "auto correlation",
              8: "cross correlation", 9: "power spectral density", 10: "energy spectral density",
              11: "probability density function", 12: "spectrum", 13: "cumulative frequency distribution",
              14: "peaks valley", 15: "stress/cycles", 16: "strain/cycles", 17: "orbit", 18: "mode indicator",
              19: "force pattern", 20: "partial power", 21: "partial coherence", 22: "eigenvalue",
              23: "eigenvector", 24: "shock response spectrum", 25: "finite impulse response filter",
              26: "multiple coherence", 27: "order function", 28: "phase compensation"}

#: SI unit of a UFF data characteristic (``ordinate_spec_data_type``), used when the file gives no unit label.
_SPEC_UNITS = {8: "m", 11: "m/s", 12: "m/s^2", 15: "Pa", 17: "s", 21: "Pa", 9: "N", 13: "N"}

_TAIL_RE = re.compile(rb"[ \t\n]-1[ \t\r\n]*$")
_HEAD_RE = re.compile(rb"^\s*-1\s*\r?\n\s*(\d+)", re.MULTILINE)


def sniff(raw: bytes, path) -> bool:
    """A UFF file: its first non-blank line is ``-1`` and the next starts with a dataset number."""
    m = _HEAD_RE.match(raw[:512])
    return m is not None


def _label(v) -> str:
    s = "" if v is None else str(v).strip()
    return "" if s.upper() == "NONE" else s


def read_uff58(src, **options) -> list[Shot]:
    """UFF dataset 58 time records, one record per measured point (see the module notes).

    Channels are named by the dataset's first id string (``id1``), else its response entity name, else
    ``node<N>:<dir>``; a name repeated within a point gets ``_2``, ``_3``.  Every id string, the node,
    direction and data characteristic go to ``meta.header["channels"]``.  Units come from the file's
    ordinate unit label (``m/s`` for a Polytec velocity channel: no decoder scale applies downstream), else
    from the SI unit of its data characteristic (11 velocity -> m/s).  t = abscissa_min + k abscissa_inc.

    Raises
    ------
    ShotReadError
        No dataset 58; a dataset that is not a time response (func_type != 1: spectra, FRFs, PSDs, ...);
        complex or unevenly spaced data; a time unit other than s; a point whose channels differ in their
        time axes; fewer values than ``num_pts`` (a truncated file).
    """
    import pyuff

    from ._binary import make_shot, quiet, real_file, uniform_time

    path = src.path
    if not _TAIL_RE.search(src.raw[-64:]):
        raise ShotReadError(path, "UFF file does not end with the '    -1' line that closes a dataset: the last "
                                  "dataset is cut (truncated file?)")
    with real_file(src) as fname, quiet(path, "reading the UFF file (pyuff)") as notes:
        u = pyuff.UFF(fname)
        types = [int(t) for t in u.get_set_types()]
        idx58 = [i for i, t in enumerate(types) if t == 58]
        sets = [u.read_sets(i) for i in idx58]
    if not idx58:
        raise ShotReadError(path, f"UFF file holds datasets {sorted(set(types))} but no dataset 58 (function at "
                                  "nodal DOF); export the time signals as UFF58")
    points: dict = {}
    for j, (i, d) in enumerate(zip(idx58, sets), start=1):
        where = f"dataset {i + 1} (UFF58 #{j}, '{_label(d.get('id1')) or _label(d.get('rsp_ent_name'))}')"
        ft = int(d.get("func_type", -1))
        if ft != 1:
            raise ShotReadError(path, f"{where} is a {FUNC_TYPES.get(ft, f'function type {ft}')} (func_type {ft}), "
                                      "not a time response (func_type 1); export the time signals, not spectra or "
                                      "FRFs")
        if int(d.get("ord_data_type", 2)) in (5, 6):
            raise ShotReadError(path, f"{where} holds complex values, expected a real time signal")
        if int(d.get("abscissa_spacing", 1)) != 1:
            raise ShotReadError(path, f"{where} has an uneven abscissa, expected evenly spaced time samples")
        xspec = int(d.get("abscissa_spec_data_type", 17))
        if xspec in (18, 19, 20):
            raise ShotReadError(path, f"{where} has a {'frequency' if xspec == 18 else 'rpm/order'} abscissa "
                                      f"(abscissa_spec_data_type {xspec}), not time; export the time signals")
        xunit = _label(d.get("abscissa_axis_units_lab")) or "s"
        tf = time_factor(xunit, path)
        y = np.asarray(d.get("data"))
        if np.iscomplexobj(y):
            raise ShotReadError(path, f"{where} holds complex values, expected a real time signal")
        n = int(d.get("num_pts", -1))
        if y.ndim != 1 or y.size != n:
            raise ShotReadError(path, f"{where} declares {n} points, {y.size} values read (truncated file?)")
        node, direction = int(d.get("rsp_node", 0)), int(d.get("rsp_dir", 0))
        name = _label(d.get("id1")) or _label(d.get("rsp_ent_name")) or f"node{node}:{direction}"
        unit = _label(d.get("ordinate_axis_units_lab")) or _SPEC_UNITS.get(int(d.get("ordinate_spec_data_type", 0)),
                                                                          "")
        axis = (n, float(d.get("abscissa_min", 0.0)) * tf, float(d.get("abscissa_inc", 0.0)) * tf)
        info = {"dataset": i + 1, "name": name, "node": node, "direction": direction,
                "ordinate_spec_data_type": int(d.get("ordinate_spec_data_type", 0)), "unit": unit,
                **{k: _label(d.get(k)) for k in ("id1", "id2", "id3", "id4", "id5", "rsp_ent_name", "ref_ent_name",
                                                  "ordinate_axis_lab")}}
        points.setdefault(node, []).append((name, y.astype(np.float64), unit, axis, info, where))
    shots = []
    n_rec = len(points)
    for k, (node, chans) in enumerate(points.items(), start=1):
        channels, units, infos = {}, {}, []
        n, t0, dt = chans[0][3]
        for name, y, unit, axis, info, where in chans:
            if axis != (n, t0, dt):
                raise ShotReadError(path, f"{where}: {axis[0]} points from {axis[1]!r} s every {axis[2]!r} s, the "
                                          f"first channel of point {node} {n} from {t0!r} s every {dt!r} s; "
                                          "expected one time axis per point")
            base, m = name, 2
            while name in channels:
                name, m = f"{base}_{m}", m + 1
            info["name"] = name
            channels[name] = y
            units[name] = unit
            infos.append(info)
        header = {"point": node, "channels": infos}
        if notes:
            header["library_notes"] = list(notes)
        t = uniform_time(path, n, t0, dt, f"point {node}")
        shots.append(make_shot(path, "uff58", t, channels, units, header, k, n_rec))
    return shots


# ---------------------------------------------------------------------------------------- Polytec refusals
def sniff_polytec(raw: bytes, path) -> bool:
    """Polytec's own scan / single-point files (``.svd``, ``.pvd``), by name."""
    from ._binary import suffix
    return suffix(path) in (".svd", ".pvd")


def read_polytec(src, **options) -> list[Shot]:
    """Refuse a Polytec ``.svd``/``.pvd`` file, saying what to export instead."""
    from ._binary import suffix
    raise ShotReadError(src.path, f"Polytec {suffix(src.path)} file: readable only through Polytec's Windows software "
                                  "(PSV / VibSoft); export the time signals as UFF (File > Export > Universal File, "
                                  "dataset 58, time domain) and read the .uff file")
