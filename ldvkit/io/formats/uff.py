"""Universal File Format (UFF) dataset 58 time records (Polytec PSV/VibSoft, LMS, ...), via pyuff; Polytec refusals.

A UFF file is a sequence of datasets, each framed by ``-1`` lines; dataset 58 (``58`` ascii, ``58b``
binary) holds one function of one measured point and direction.  ldvkit reads the *time responses*
(function type 1), each in the unit the file states, and makes one record per dataset unless the file says
that datasets were acquired together (the grouping rule in :func:`read_uff58`).  Spectra, FRFs, PSDs and
the other function types are refused, as are Polytec's own ``.svd``/``.pvd`` files (readable only through
Polytec's software).
"""
from __future__ import annotations

import os
import re
import tempfile

import numpy as np

from ...shot import Shot
from .._common import ShotReadError
from ._binary import make_shot, quiet, real_file, suffix, uniform_time
from ._util import ordered_channels, time_factor
from .keysight import _even_interval

__all__ = ["sniff", "read_uff58", "sniff_polytec", "read_polytec", "FUNC_TYPES", "uff58_set", "uff58_bytes",
           "format_uff58", "acquisitions"]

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

_HEAD_RE = re.compile(rb"^\s*-1\s*\r?\n\s*(\d+)", re.MULTILINE)


def sniff(raw: bytes, path) -> bool:
    """A UFF file: its first non-blank line is ``-1`` and the next starts with a dataset number."""
    m = _HEAD_RE.match(raw[:512])
    return m is not None


def _label(v) -> str:
    s = "" if v is None else str(v).strip()
    return "" if s.upper() == "NONE" else s


def read_uff58(src, **options) -> list[Shot]:
    """UFF dataset 58 time records: one record per acquisition (the grouping rule below).

    **Grouping.** Datasets form one record only when the file says they were acquired together: they
    share the time axis (``num_pts``, ``abscissa_min``, ``abscissa_inc``) *and* a reference/response
    pairing links them.  A dataset is a *response* when it names a reference DOF other than its own
    (``ref_node`` != 0 and (``ref_node``, ``ref_dir``) != (``rsp_node``, ``rsp_dir``)); a *reference* is a
    dataset that is not a response and whose response DOF (``rsp_node``, ``rsp_dir``) is the reference DOF
    a response names.  A record is one reference and the responses (same time axis) that name it.  The
    file's order says which responses belong to which copy of a reference (a scan re-records its
    reference channel at every point): when the first response naming it comes before its first copy,
    the file writes a reference after its responses and each response pairs with the nearest copy after
    it (none after it: a record of its own); otherwise each pairs with the nearest copy before it.
    Every other dataset is a record of its own, whatever its node: two datasets at the same response node
    are *not* two channels of one acquisition for that reason alone (a multi-point set re-measuring node
    1 gives two records; ``meta.header["notes"]`` then says how to join such records in a manifest,
    ``scan.uff#1+scan.uff#4``, when the experimenter knows they were one acquisition).  Records come in the order of
    their first dataset.

    Channels are named by the dataset's first id string (``id1``), else its response entity name, else
    ``node<N>:<dir>``; a name repeated within a record gets ``_2``, ``_3`` (every channel of a record has its
    own name).  Every id string, the dataset number, node, direction, reference DOF and data characteristic
    go to ``meta.header["channels"]``; ``meta.header["point"]`` is the response node of the record's first
    response (of its only dataset for a one-dataset record), ``meta.header["datasets"]`` the datasets'
    numbers in the file.  Units come from the file's ordinate unit label (``m/s`` for a Polytec velocity
    channel: no decoder scale applies downstream), else from the SI unit of its data characteristic
    (11 velocity -> m/s).  t = abscissa_min + k abscissa_inc.  The closing ``-1`` line may be padded with
    blanks (fixed-width lines are often padded to 80 columns).

    Raises
    ------
    ShotReadError
        No dataset 58; a dataset that is not a time response (func_type != 1: spectra, FRFs, PSDs, ...);
        complex or unevenly spaced data; a time unit other than s; fewer values than ``num_pts`` (a truncated
        file); a file that does not end with the ``-1`` closing a dataset (a cut dataset).
    """
    import pyuff  # lazy: pyuff (~0.2 s) only when a UFF file is read or written

    path = src.path
    if not _closed(src.raw):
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
    dsets = []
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
        ref = (_int(d.get("ref_node")), _int(d.get("ref_dir")))
        name = _label(d.get("id1")) or _label(d.get("rsp_ent_name")) or f"node{node}:{direction}"
        unit = _label(d.get("ordinate_axis_units_lab")) or _SPEC_UNITS.get(int(d.get("ordinate_spec_data_type", 0)),
                                                                          "")
        axis = (n, float(d.get("abscissa_min", 0.0)) * tf, float(d.get("abscissa_inc", 0.0)) * tf)
        info = {"dataset": i + 1, "name": name, "node": node, "direction": direction,
                "ref_node": ref[0], "ref_dir": ref[1],
                "ordinate_spec_data_type": int(d.get("ordinate_spec_data_type", 0)), "unit": unit,
                **{k: _label(d.get(k)) for k in ("id1", "id2", "id3", "id4", "id5", "rsp_ent_name", "ref_ent_name",
                                                  "ordinate_axis_lab")}}
        dsets.append({"name": name, "y": y.astype(np.float64), "unit": unit, "axis": axis, "info": info,
                      "rsp": (node, direction), "ref": ref})
    shots = []
    groups = acquisitions(dsets)
    n_rec = len(groups)
    # one-dataset records at one node on one time axis: say how to join them if the experimenter knows they were
    # acquired together (the file does not say so)
    alone: dict = {}
    for k, g in enumerate(groups, start=1):
        if len(g) == 1:
            alone.setdefault((dsets[g[0]]["rsp"][0], dsets[g[0]]["axis"]), []).append(k)
    hint, file_name = {}, path.replace("\\", "/").rsplit("/", 1)[-1]
    for (node, _), ks in alone.items():
        if len(ks) > 1:
            for k in ks:
                hint[k] = (f"records {', '.join(f'#{j}' for j in ks)} are datasets at node {node} on one time axis "
                           "that the file does not pair (no reference/response DOF): read as separate records; "
                           "if they are one acquisition, join them in shots.csv as "
                           f"{'+'.join(f'{file_name}#{j}' for j in ks)}")
    for k, members in enumerate(groups, start=1):
        chans = [dsets[m] for m in members]
        channels, units, infos = {}, {}, []
        n, t0, dt = chans[0]["axis"]
        for c in chans:
            name = base = c["name"]
            m = 2
            while name in channels:
                name, m = f"{base}_{m}", m + 1
            info = dict(c["info"], name=name)
            channels[name] = c["y"]
            units[name] = c["unit"]
            infos.append(info)
        resp = [c for c in chans if _is_response(c)]
        node = (resp or chans)[0]["rsp"][0]
        header = {"point": node, "datasets": [c["info"]["dataset"] for c in chans], "channels": infos}
        if len(chans) > 1:
            header["reference"] = "node {} dir {}".format(*resp[0]["ref"])
        if k in hint:
            header["notes"] = [hint[k]]
        if notes:
            header["library_notes"] = list(notes)
        t = uniform_time(path, n, t0, dt, f"record {k} (datasets {', '.join(map(str, header['datasets']))})")
        shots.append(make_shot(path, "uff58", t, channels, units, header, k, n_rec))
    return shots


def _int(v) -> int:
    try:
        return int(v)
    except (TypeError, ValueError):
        return 0


def _closed(raw: bytes) -> bool:
    """`raw` ends with the ``-1`` that closes a dataset, then only blanks and line ends (UFF lines are often padded
    to 80 columns; pyuff writes a binary dataset's ``    -1`` right after its data bytes)."""
    tail = raw[-4096:].rstrip()
    return tail.endswith(b"-1") and len(tail) > 2 and tail[-3:-2] in (b" ", b"\t", b"\n", b"\r")


def _is_response(d) -> bool:
    """A dataset that names a reference DOF other than its own (see :func:`read_uff58`)."""
    return d["ref"][0] != 0 and d["ref"] != d["rsp"]


def acquisitions(dsets: list[dict]) -> list[list[int]]:
    """Group datasets into records by the rule of :func:`read_uff58`.

    Parameters
    ----------
    dsets : list of dict
        One per dataset, in file order, with ``axis`` (n, t0 [s], dt [s]), ``rsp`` and ``ref``
        ((node, direction) tuples).

    Returns
    -------
    list of list of int
        The datasets' indices of each record, in file order, records in the order of their first dataset.
    """
    owner = list(range(len(dsets)))
    resp = [_is_response(d) for d in dsets]
    for key in {(d["ref"], d["axis"]) for d, r in zip(dsets, resp) if r}:
        ref, axis = key
        copies = [j for j, d in enumerate(dsets) if not resp[j] and d["rsp"] == ref and d["axis"] == axis]
        answers = [j for j, d in enumerate(dsets) if resp[j] and d["ref"] == ref and d["axis"] == axis]
        if not copies:
            continue
        after = answers[0] < copies[0]         # the file writes the reference after its responses
        for q in answers:
            p = next((c for c in copies if c > q), None) if after else max(c for c in copies if c < q)
            if p is not None:
                owner[q] = p
    groups: dict[int, list[int]] = {}
    for j, o in enumerate(owner):
        groups.setdefault(o, []).append(j)
    return sorted(groups.values(), key=lambda g: g[0])


# ---------------------------------------------------------------------------------------- writer
def uff58_set(data, *, dt, t0=0.0, node=1, direction=3, id1="Vib", unit="m/s", spec=11, func_type=1, binary=0,
              rsp_ent_name="point", ref_node=0, ref_dir=0, id2="ldvkit test") -> dict:
    """One UFF58 dataset for pyuff's writer: real double values, evenly spaced from `t0` [s] every `dt` [s].

    `node`/`direction` are the response DOF, `ref_node`/`ref_dir` the reference DOF (0: none), `spec` the
    ordinate's data characteristic (11 velocity, 0 unknown), `unit` its unit label, `binary` 1 for 58b.
    """
    import pyuff  # lazy: pyuff (~0.2 s) only when a UFF file is read or written
    data = np.asarray(data, dtype=np.float64)
    return pyuff.prepare_58(binary=binary, id1=id1, id2=id2, id3="NONE", id4="NONE", id5="NONE",
                            func_type=func_type, ver_num=0, load_case_id=0, rsp_ent_name=rsp_ent_name,
                            rsp_node=node, rsp_dir=direction, ref_ent_name="NONE", ref_node=ref_node,
                            ref_dir=ref_dir, ord_data_type=4, num_pts=data.size, abscissa_spacing=1,
                            abscissa_min=t0, abscissa_inc=dt, z_axis_value=0.0, abscissa_spec_data_type=17,
                            abscissa_axis_units_lab="s", ordinate_spec_data_type=spec,
                            ordinate_axis_units_lab=unit, ordinate_len_unit_exp=0, ordinate_force_unit_exp=0,
                            ordinate_temp_unit_exp=0, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
                            abscissa_temp_unit_exp=0, orddenom_spec_data_type=0, orddenom_len_unit_exp=0,
                            orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
                            z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
                            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", data=data,
                            x=t0 + np.arange(data.size) * dt)


def uff58_bytes(sets: list[dict]) -> bytes:
    """The bytes pyuff writes for the datasets `sets` (:func:`uff58_set`), in order."""
    import pyuff  # lazy: pyuff (~0.2 s) only when a UFF file is read or written
    fd, name = tempfile.mkstemp(suffix=".uff")
    os.close(fd)
    try:
        os.unlink(name)                      # pyuff's "add" mode creates the file
        pyuff.UFF(name).write_sets(sets, mode="add")
        with open(name, "rb") as f:
            return f.read()
    finally:
        if os.path.exists(name):
            os.unlink(name)


#: id1 of the datasets :func:`format_uff58` writes: the LDV channel, the trigger; further channels ``Ch3``..
UFF_NAMES = ("Vib", "Ref1")


def uff_channel_name(i: int) -> str:
    """The name :func:`read_uff58` gives the i-th (0-based, LDV first) channel :func:`format_uff58` writes."""
    return UFF_NAMES[i] if i < len(UFF_NAMES) else f"Ch{i + 1}"


def format_uff58(shot: Shot) -> bytes:
    """A UFF58b file of `shot` (one acquisition, as a Polytec point export): one binary dataset per channel.

    The trigger (second channel) is the reference: ``Ref1`` at response DOF (node 1, scalar direction 0); the
    LDV channel ``Vib`` and any further channels (``Ch3``..) are responses at node = the shot's particle
    (1 if unknown), direction +x (1), naming (1, 0) as their reference, so that :func:`read_uff58` reads the
    file back as one record.  Values in the shot's units (``V`` for a decoder voltage: the experiment's
    scale applies); t = abscissa_min + k abscissa_inc from the shot's first time and mean interval.
    Raises ValueError for NaN samples or an uneven time axis.
    """
    names = ordered_channels(shot)
    dt = _even_interval(shot)
    t0 = float(shot.time[0])
    point = int(shot.meta.particle) if shot.meta.particle else 1
    sets = []
    for i, n in enumerate(names):
        y = np.asarray(shot.channels[n], dtype=np.float64)
        if np.isnan(y).any():
            raise ValueError(f"channel {n}: NaN at sample {int(np.argmax(np.isnan(y)))}; instrument files hold "
                             "numbers")
        unit = shot.units.get(n, "") or "NONE"
        spec = {"m/s": 11, "m": 8, "m/s^2": 12}.get(unit, 0)
        dof = dict(node=1, direction=0) if i == 1 else dict(node=point, direction=1, ref_node=1, ref_dir=0)
        sets.append(uff58_set(y, dt=dt, t0=t0, id1=uff_channel_name(i), unit=unit, spec=spec, binary=1,
                              id2=f"ldvkit channel {n}", **dof))
    return uff58_bytes(sets)


# ---------------------------------------------------------------------------------------- Polytec refusals
def sniff_polytec(raw: bytes, path) -> bool:
    """Polytec's own scan / single-point files (``.svd``, ``.pvd``), by name."""
    return suffix(path) in (".svd", ".pvd")


def read_polytec(src, **options) -> list[Shot]:
    """Refuse a Polytec ``.svd``/``.pvd`` file, saying what to export instead."""
    raise ShotReadError(src.path, f"Polytec {suffix(src.path)} file: readable only through Polytec's Windows software "
                                  "(PSV / VibSoft); export the time signals as UFF (File > Export > Universal File, "
                                  "dataset 58, time domain) and read the .uff file")
