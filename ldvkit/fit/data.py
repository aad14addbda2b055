"""The data a fit compares with the simulator: the leading-pulse window of every aligned shot.

:func:`load` reads each folder with the report's pipeline (:func:`ldvkit.io.read_folder`,
:func:`ldvkit.align.process`, :func:`ldvkit.stitch.stitch` with ``rescale=False``: with dissipation the
Hertz rescaling is not exact, so every trace stays at its own impact velocity) and keeps, per trace:

- its impact velocity ``v0`` (the manifest's ``striker_velocity_m_s``; where missing the nominal of
  experiment.toml, with a note);
- its noise ``sigma`` (m/s): the standard deviation of its pre-impact samples (t < 0,
  :func:`ldvkit.analysis.noise_sigma`), the weight of each of its samples being ``1 / sigma``;
- its leading-pulse window: from ``t_a(n) - 10 us`` to ``min(t_a(n) + 120 us, 2 t_a(N) - t_a(n))``, with
  ``t_a(n)`` the first time the lossless simulation of the folder's chain has ``v_n > 0.05 v0`` (at the
  nominal v0, moved to the shot's own v0 by ``t ~ v0^(-1/5)``) and N the last bead: the window closes
  before the wall echo can reach the particle; a window shorter than 30 us is dropped.

Shots are grouped by impact velocity (a gap of more than 15 % between sorted v0 starts a new group):
a group is one nominal striker velocity, with its own v0 parameter under ``--free v0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import align, io
from .. import stitch as _stitch
from ..analysis import noise_sigma
from . import laws as _laws

__all__ = ["FolderData", "FitData", "load", "from_map", "combine", "WINDOW_BEFORE_S", "WINDOW_AFTER_S", "ARRIVAL_FRACTION",
           "GROUP_GAP", "MIN_WINDOW_S"]

#: The window opens this long before the arrival (s) ...
WINDOW_BEFORE_S = 10e-6
#: ... and closes this long after it (s; the leading-peak window of the literature), or before the wall echo.
WINDOW_AFTER_S = 120e-6
#: Arrival: first time the particle's velocity exceeds this fraction of v0.
ARRIVAL_FRACTION = 0.05
#: Sorted impact velocities more than this far apart (relative) start a new v0 group.
GROUP_GAP = 0.15
#: Windows shorter than this (s) are not fitted (the last beads before the wall).
MIN_WINDOW_S = 30e-6


@dataclass
class FolderData:
    """One folder's fitted traces.

    Attributes
    ----------
    label : str
        The folder's name (made unique among the folders of one fit).
    path : str
    experiment : ldvkit.experiment.Experiment
    chain : sim.Chain
        The chain experiment.toml describes.
    smap : SurfaceMap
        The raw-stitched map (each trace at its own v0).
    traces : list of dict
        One per fitted trace: ``rep`` and ``ip`` (indices into ``smap.v``), ``particle``, ``repetition``,
        ``v0`` (m/s), ``group`` (index into ``groups``), ``sigma`` (m/s), ``i0``, ``i1`` (window as sample
        indices into ``smap.t``).
    groups : list of dict
        ``{"label", "v0_m_s"}`` (mean v0 of the group's fitted traces).
    t_end : float, s
        Simulated record length (the last window end, plus a margin).
    notes : list of str
    """

    label: str
    path: str
    experiment: object
    chain: object
    smap: object
    traces: list
    groups: list
    t_end: float
    notes: list = field(default_factory=list)

    @property
    def v0_nominal(self) -> float:
        return float(self.experiment.striker.velocity_m_s)

    @property
    def striker_radius_m(self) -> float:
        return float(self.experiment.striker.radius_m)

    def light_beads(self) -> np.ndarray:
        """0-based indices of the light beads (the smaller of two diameters), empty for a monomer chain."""
        d = np.asarray(self.experiment.chain.diameters_mm, dtype=float)
        if np.allclose(d, d.max(), rtol=1e-9):
            return np.zeros(0, int)
        return np.nonzero(np.isclose(d, d.min(), rtol=1e-9))[0]


@dataclass
class FitData:
    """Every folder's fitted traces, flattened for the residual vector.

    Attributes
    ----------
    folders : list of FolderData
    t, d, w : ndarray, shape (n_points,)
        Sample times (s, t = 0 at the impact), measured velocities (m/s) and weights ``1 / sigma`` (1/(m/s)).
    trace : ndarray of int, shape (n_points,)
        Index of each sample's trace in ``index``.
    index : list of tuple
        ``(folder, trace)`` of each trace.
    """

    folders: list
    t: np.ndarray
    d: np.ndarray
    w: np.ndarray
    trace: np.ndarray
    index: list

    @property
    def n_points(self) -> int:
        return int(self.t.size)

    def offsets(self) -> np.ndarray:
        """Start of each trace's samples in the flat arrays, plus the end."""
        return np.concatenate([[0], np.cumsum(np.bincount(self.trace, minlength=len(self.index)))])


def _groups(v0s):
    """Group index of each v0 (sorted v0 more than GROUP_GAP apart start a new group) and the group means."""
    order = np.argsort(v0s)
    gid = np.zeros(len(v0s), int)
    g = 0
    for a, b in zip(order[:-1], order[1:]):
        if v0s[b] > v0s[a] * (1 + GROUP_GAP):
            g += 1
        gid[b] = g
    means = [float(np.mean(v0s[gid == k])) for k in range(g + 1)]
    return gid, means


def arrivals(chain, striker_radius_m, v0, t_end, sample_rate=5e6):
    """First time (s) each bead's velocity exceeds :data:`ARRIVAL_FRACTION` v0 in the lossless chain (inf if never)."""
    res = _laws.simulate(chain, striker_radius_m, v0, t_end, sample_rate=sample_rate)
    above = res.v > ARRIVAL_FRACTION * v0
    hit = above.any(axis=1)
    return np.where(hit, res.t[np.argmax(above, axis=1)], np.inf)


def _load_folder(folder, label, *, jobs, progress):
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"shot folder {folder} does not exist or is not a directory")
    shotset = io.read_folder(folder, progress=progress, lazy=True)
    if len(shotset.shots) == 0:
        raise ValueError(f"{folder}: no shot could be read ({len(shotset.errors)} unreadable)")
    exp = shotset.experiment
    try:
        chain = exp.chain.to_sim()
    except ValueError as e:
        raise ValueError(f"{folder}/experiment.toml: the chain cannot be simulated ({e})") from e
    processed = align.process(shotset, progress=progress, jobs=jobs)
    if not processed.ok:
        raise ValueError(f"{folder}: no usable shot (all {len(processed.records)} rejected)")
    smap = _stitch.stitch(processed, exp, rescale=False)
    return from_map(smap, exp, label, path=str(folder), chain=chain)


def from_map(smap, exp, label, *, path="", chain=None) -> FolderData:
    """A folder's fit data from its raw-stitched map (each trace at its own v0) and its experiment.

    Parameters
    ----------
    smap : SurfaceMap
        t = 0 at the impact, pre-impact samples (t < 0) for the noise; ``striker_velocity_m_s`` each trace's v0.
    exp : ldvkit.experiment.Experiment
    label : str
    path : str
    chain : sim.Chain, optional
        Default ``exp.chain.to_sim()``.
    """
    folder = path or label
    chain = exp.chain.to_sim() if chain is None else chain
    notes = []
    v0 = np.array(smap.striker_velocity_m_s, dtype=float)
    have = ~smap.missing
    unknown = have & ~(np.isfinite(v0) & (v0 > 0))
    if unknown.any():
        notes.append(f"{label}: {int(unknown.sum())} shots without striker_velocity_m_s in the manifest are fitted "
                     f"at the nominal v0 = {exp.striker.velocity_m_s:g} m/s of experiment.toml")
        v0 = np.where(unknown, exp.striker.velocity_m_s, v0)
    sigma = noise_sigma(smap)
    bad = have & ~(np.isfinite(sigma) & (sigma > 0))
    if bad.any():
        raise ValueError(f"{folder}: {int(bad.sum())} traces have no pre-impact samples to estimate their noise "
                         f"(the fit weights each sample by 1/sigma of its trace's samples at t < 0)")
    v_nom = float(exp.striker.velocity_m_s)
    t_max = float(smap.t[-1])
    # arrivals at the nominal v0, over the record (times scale as v0^-1/5: the slowest shot arrives last)
    v_lo = float(np.min(v0[have]))
    t_sim = min(t_max * (v_lo / v_nom) ** -0.2 + 50e-6, 0.1)
    t_arr = arrivals(chain, exp.striker.radius_m, v_nom, t_sim)
    t_wall = t_arr[-1]
    if not math.isfinite(t_wall):
        notes.append(f"{label}: the leading pulse does not reach the wall within the record; windows close "
                     f"{WINDOW_AFTER_S * 1e6:g} us after the arrival")
    gid, means = _groups(v0[have])
    gmap = np.full(v0.shape, -1)
    gmap[have] = gid
    traces = []
    dropped = 0
    t = smap.t
    for ir in range(smap.n_rep):
        for ip, p in enumerate(smap.particles):
            if not have[ir, ip]:
                continue
            s = (v0[ir, ip] / v_nom) ** -0.2
            ta = t_arr[p - 1]
            t0 = (ta - WINDOW_BEFORE_S) * s
            t1 = min(ta + WINDOW_AFTER_S, 2 * t_wall - ta) * s
            i0, i1 = int(np.searchsorted(t, t0)), int(np.searchsorted(t, t1))
            seg = smap.v[ir, ip, i0:i1]
            if not math.isfinite(ta) or t1 - t0 < MIN_WINDOW_S or i1 - i0 < 8 or not np.all(np.isfinite(seg)):
                dropped += 1
                continue
            traces.append(dict(rep=ir, ip=ip, particle=int(p), repetition=int(smap.repetitions[ir]),
                               v0=float(v0[ir, ip]), group=int(gmap[ir, ip]), sigma=float(sigma[ir, ip]),
                               i0=i0, i1=i1))
    if not traces:
        raise ValueError(f"{folder}: no trace has a usable leading-pulse window (before the wall echo, "
                         f"at least {MIN_WINDOW_S * 1e6:g} us inside the record)")
    if dropped:
        notes.append(f"{label}: {dropped} traces not fitted (their leading-pulse window is shorter than "
                     f"{MIN_WINDOW_S * 1e6:g} us before the wall echo, or runs past the record)")
    groups = []
    for k, m in enumerate(means):
        groups.append({"label": f"{label}@{m:.3g}", "v0_m_s": m})
    t_end = max(float(t[tr["i1"] - 1]) for tr in traces) * 1.02 + 20e-6
    return FolderData(label, str(path), exp, chain, smap, traces, groups, t_end, notes)


def load(folders, *, jobs=1, progress=False) -> FitData:
    """Read, align and stitch each folder and collect its leading-pulse windows (module docstring).

    Parameters
    ----------
    folders : sequence of path
    jobs : int
        Worker processes for the alignment (:func:`ldvkit.align.process`).
    progress : bool

    Returns
    -------
    FitData

    Raises
    ------
    ValueError
        A folder with no usable shot, no noise estimate, or no usable window (the folder named).
    OSError
        A folder that does not exist.
    """
    out, seen = [], {}
    for f in folders:
        name = Path(f).resolve().name or "folder"
        k = seen.get(name, 0)
        seen[name] = k + 1
        label = name if k == 0 else f"{name}-{k + 1}"
        out.append(_load_folder(f, label, jobs=jobs, progress=progress))
    return combine(out)


def combine(folder_data) -> FitData:
    """Flatten the fitted windows of some :class:`FolderData` into one :class:`FitData`."""
    out = list(folder_data)
    ts, ds, ws, tid, index = [], [], [], [], []
    for fi, fd in enumerate(out):
        for ti, tr in enumerate(fd.traces):
            seg = slice(tr["i0"], tr["i1"])
            ts.append(fd.smap.t[seg])
            ds.append(fd.smap.v[tr["rep"], tr["ip"], seg])
            ws.append(np.full(tr["i1"] - tr["i0"], 1.0 / tr["sigma"]))
            tid.append(np.full(tr["i1"] - tr["i0"], len(index)))
            index.append((fi, ti))
    return FitData(out, np.concatenate(ts), np.concatenate(ds).astype(float), np.concatenate(ws),
                   np.concatenate(tid), index)
