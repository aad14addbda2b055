"""The fit's model: its parameters, the simulations one evaluation needs, and the weighted residuals.

Parameters (:func:`build_problem`): the law's coefficient(s) always (and the drag rate with ``drag``);
one time offset per v0 group always (a nuisance: the impact detection leaves a common sub-microsecond
offset between the measured traces and the simulation, which otherwise biases the coefficient); with
``free``: ``E`` (Pa, every folder), ``light_diameter`` (mm, one per folder whose chain has light beads, with
a Gaussian prior of width ``diameter_tol_mm`` around experiment.toml's value), ``v0`` (m/s, one per v0
group: every shot of the group scales with it) and ``scale`` (the LDV scale factor, dimensionless, 1 =
experiment.toml's). ``v0``, ``scale`` and ``E`` together are refused: Hertz chains are exactly degenerate
along (dln v0, dln scale, dln E) = (1, -1, -1/2).

Shots at nearly the same v0 share one simulation (:data:`V0_GRID_REL`): each trace's v0 is rounded to a
geometric grid of relative step 0.5 %, the grid velocity is simulated and the trace is predicted from it
by the Hertz rescaling ``v(t) = s v_g(t s^(1/5))``, ``s = v0 / v_g``. The rescaling is exact for the
elastic part; only the dissipative part's own v0 dependence is approximated, over at most 0.25 % in v0:
tests/test_fit.py measures that error at a few hundredths of the noise (docs/DESIGN.md).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import laws as _laws

__all__ = ["Param", "Problem", "build_problem", "V0_GRID_REL", "FREE_NAMES", "DegenerateError", "SIM_RATE_HZ"]

#: Relative step of the v0 grid shared by nearby shots (0 simulates every shot at its own v0).
V0_GRID_REL = 5e-3
#: Names ``--free`` accepts.
FREE_NAMES = ("E", "light_diameter", "v0", "scale")
#: Sample rate of the fit's simulations, Hz (linear interpolation between samples: error ~1e-4 of the peak).
SIM_RATE_HZ = 5e6


class DegenerateError(ValueError):
    """A free-parameter set the data cannot determine (the exact Hertz degeneracy)."""


@dataclass(frozen=True)
class Param:
    """One fitted parameter: physical value = internal value x ``typical``.

    ``kind``: ``"law"`` (a coefficient, ``key`` its name), ``"drag"``, ``"light_diameter"`` (``key`` the folder
    index), ``"t_offset"``, ``"E"``, ``"v0"`` (``key`` the global group index, as for ``"t_offset"``), ``"scale"``.
    ``step``: forward-difference step, internal units. ``prior``: ``(mean, std)`` in physical units or None.
    """

    name: str
    unit: str
    kind: str
    key: object
    start: float
    lo: float
    hi: float
    typical: float
    step: float
    prior: tuple | None = None


def _grid(v0, rel):
    if rel <= 0:
        return np.asarray(v0, dtype=float)
    q = math.log1p(rel)
    return np.exp(np.round(np.log(v0) / q) * q)


@dataclass
class Problem:
    """Everything one evaluation needs, picklable (sent to workers for bootstrap replicates).

    Attributes
    ----------
    law : str or None
    params : list of Param
    folders : list of dict
        ``label``, ``chainspec`` (ChainSpec), ``striker_radius_m``, ``t_end``, ``light`` (0-based light beads),
        ``v_nominal``.
    t, d, w : ndarray (n_points,)
        Sample times (s), measured velocities (m/s), weights 1/sigma.
    trace : ndarray of int (n_points,)
    tr_folder, tr_particle, tr_group : ndarray of int (n_traces,)
    tr_v0, tr_vgrid : ndarray (n_traces,), m/s
    groups : list of dict
        ``label``, ``v0_m_s``, ``folder``.
    counts : ndarray (n_traces,) or None
        Bootstrap multiplicity of each trace (None: every trace once).
    """

    law: str | None
    params: list
    folders: list
    t: np.ndarray
    d: np.ndarray
    w: np.ndarray
    trace: np.ndarray
    tr_folder: np.ndarray
    tr_particle: np.ndarray
    tr_group: np.ndarray
    tr_v0: np.ndarray
    tr_vgrid: np.ndarray
    groups: list
    counts: np.ndarray | None = None

    # ---- parameters --------------------------------------------------------------------------
    @property
    def names(self) -> list:
        return [p.name for p in self.params]

    def x0(self) -> np.ndarray:
        return np.array([p.start / p.typical for p in self.params])

    def bounds(self):
        return (np.array([p.lo / p.typical for p in self.params]), np.array([p.hi / p.typical for p in self.params]))

    def values(self, x) -> np.ndarray:
        """Physical values of the internal vector ``x``."""
        return np.asarray(x, dtype=float) * np.array([p.typical for p in self.params])

    def state(self, x) -> dict:
        """``x`` resolved into what the simulations and the prediction need."""
        vals = self.values(x)
        st = {"coeffs": {}, "drag": None, "E": None, "scale": 1.0, "t_off": np.zeros(len(self.groups)),
              "light": {}, "k": np.ones(len(self.groups))}
        for p, v in zip(self.params, vals):
            if p.kind == "law":
                st["coeffs"][p.key] = float(v)
            elif p.kind == "drag":
                st["drag"] = float(v)
            elif p.kind == "E":
                st["E"] = float(v)
            elif p.kind == "scale":
                st["scale"] = float(v)
            elif p.kind == "t_offset":
                st["t_off"][p.key] = float(v)
            elif p.kind == "light_diameter":
                st["light"][p.key] = float(v)
            elif p.kind == "v0":
                st["k"][p.key] = float(v) / self.groups[p.key]["v0_m_s"]
        return st

    def chain(self, fi, st, *, bead_delta_mm=None):
        """The sim.Chain of folder ``fi`` with the fitted E and light diameter; ``bead_delta_mm = (b, dd)`` also
        moves bead ``b``'s (0-based) diameter by ``dd`` mm (:func:`ldvkit.fit.engine.diameter_covariance`)."""
        f = self.folders[fi]
        spec = f["chainspec"]
        changes = {}
        if st["E"] is not None:
            changes["E_Pa"] = st["E"]
        if fi in st["light"] or bead_delta_mm is not None:
            d = np.asarray(spec.diameters_mm, dtype=float).copy()
            if fi in st["light"]:
                d[f["light"]] = st["light"][fi]
            if bead_delta_mm is not None:
                d[bead_delta_mm[0]] += bead_delta_mm[1]
            changes["diameters_mm"] = d.tolist()
        if changes:
            spec = dataclasses.replace(spec, **changes)
        return spec.to_sim()

    # ---- simulations ---------------------------------------------------------------------------
    def sim_jobs(self, x, law=None, *, lossless=False):
        """The simulations one evaluation at ``x`` needs: a list of (key, job) with job a tuple for
        :func:`run_job`; key = (folder, grid velocity) -> the traces it serves."""
        st = self.state(x)
        law = self.law if law is None else law
        jobs = []
        keys = {}
        for j in range(self.tr_folder.size):
            key = (int(self.tr_folder[j]), float(self.tr_vgrid[j]), int(self.tr_group[j]))
            keys.setdefault(key, []).append(j)
        chains = {}
        offsets = np.concatenate([[0], np.cumsum(np.bincount(self.trace, minlength=self.tr_folder.size))])
        for (fi, vg, g), served in keys.items():
            if fi not in chains:
                chains[fi] = self.chain(fi, st)
            f = self.folders[fi]
            queries = []
            for j in served:
                s = self.tr_v0[j] / vg
                tj = self.t[offsets[j]:offsets[j + 1]]
                queries.append((int(self.tr_particle[j]) - 1, (tj + st["t_off"][g]) * s ** 0.2))
            job = (chains[fi], f["striker_radius_m"], vg * st["k"][g], f["t_end"], None if lossless else law,
                   {} if lossless else st["coeffs"], None if lossless else st["drag"], queries)
            jobs.append((served, job))
        return jobs

    def assemble(self, x, served_lists, outputs) -> np.ndarray:
        """The model prediction (m/s) at every data sample from the jobs' outputs."""
        st = self.state(x)
        pred = np.empty_like(self.d)
        offsets = np.concatenate([[0], np.cumsum(np.bincount(self.trace, minlength=self.tr_folder.size))])
        for served, out in zip(served_lists, outputs):
            for j, vals in zip(served, out):
                s = self.tr_v0[j] / self.tr_vgrid[j]
                pred[offsets[j]:offsets[j + 1]] = st["scale"] * s * vals
        return pred

    def residuals(self, x, pred) -> np.ndarray:
        """Weighted residuals ``w (d - pred)`` (times sqrt of the bootstrap counts), then the prior terms."""
        r = self.w * (self.d - pred)
        if self.counts is not None:
            r = r * np.sqrt(self.counts[self.trace])
        pri = []
        vals = self.values(x)
        for p, v in zip(self.params, vals):
            if p.prior is not None:
                pri.append((v - p.prior[0]) / p.prior[1])
        return np.concatenate([r, np.array(pri)]) if pri else r

    @property
    def n_priors(self) -> int:
        return sum(p.prior is not None for p in self.params)


def run_job(job):
    """Simulate one grid velocity and interpolate the served traces at their query times (a worker task).

    Returns
    -------
    list of ndarray
        The simulated velocity (m/s, at the grid v0) at each query's times; 0 before the impact.
    """
    chain, r_s, v0, t_end, law, coeffs, drag, queries = job
    res = _laws.simulate(chain, r_s, v0, t_end, law=law, coeffs=coeffs, drag_rate=drag, sample_rate=SIM_RATE_HZ)
    return [np.interp(tq, res.t, res.v[ip], left=0.0, right=np.nan) for ip, tq in queries]


def run_jobs(jobs):
    """:func:`run_job` on each of ``jobs`` (one executor task: a chunk of simulations)."""
    return [run_job(j) for j in jobs]


def folder_entry(fd) -> dict:
    """What a :class:`Problem` keeps of a :class:`~ldvkit.fit.data.FolderData` (its chain and striker)."""
    return {"label": fd.label, "chainspec": fd.experiment.chain, "striker_radius_m": fd.striker_radius_m,
            "t_end": fd.t_end, "light": fd.light_beads(), "v_nominal": fd.v0_nominal}


def check_free(free) -> list:
    """Validate a ``--free`` set; returns it without duplicates.

    Raises
    ------
    DegenerateError
        ``v0``, ``scale`` and ``E`` together (the exact Hertz degeneracy, explained).
    ValueError
        An unknown name (the valid ones listed).
    """
    free = list(dict.fromkeys(free))
    for n in free:
        if n not in FREE_NAMES:
            raise ValueError(f"--free {n!r}: unknown parameter; use some of {', '.join(FREE_NAMES)}")
    if {"v0", "scale", "E"} <= set(free):
        raise DegenerateError(
            "--free v0,scale,E: not identifiable together. A Hertz chain is exactly self-similar: velocities scale "
            "as v0 and times as (m/beta)^(2/5) v0^(-1/5), so the traces fix only scale x v0 and E x v0^(1/2); "
            "the direction (dln v0, dln scale, dln E) = (1, -1, -1/2) leaves every trace unchanged. Fix one of "
            "them (v0 from the striker measurement, or the LDV scale from its calibration).")
    return free


def build_problem(data, law, *, drag=False, free=(), diameter_tol_mm=0.0025, v0_grid_rel=V0_GRID_REL):
    """The :class:`Problem` of fitting ``law`` to ``data``.

    Parameters
    ----------
    data : ldvkit.fit.data.FitData
    law : str or None
        None fits no contact law (``drag`` then, or only the nuisance and ``free`` parameters).
    drag : bool
        Also fit on-site drag (its rate 1/tau, 1/s).
    free : sequence of str
        Among :data:`FREE_NAMES`.
    diameter_tol_mm : float, mm
        Width (standard deviation) of the light-bead diameter's prior (the grade tolerance).
    v0_grid_rel : float
        Relative step of the shared v0 grid (module docstring; 0: every shot simulated at its own v0).

    Raises
    ------
    DegenerateError
        ``v0``, ``scale`` and ``E`` all free.
    ValueError
        An unknown free name, a law the simulator lacks, ``light_diameter`` on chains without light beads.
    """
    free = check_free(free)
    params = []
    if law is not None:
        for lp in _laws.law_params(law):
            typ = lp.start
            params.append(Param(lp.name, lp.unit, "law", lp.name, lp.start, lp.lo, lp.hi, typ,
                                2e-4 if lp.name == "eps" else 0.01))
    if drag:
        d = _laws.DRAG
        if not hasattr(_laws.sim, "Dissipation"):
            raise ValueError("--drag needs sim.Dissipation (on-site drag), which this sim lacks")
        params.append(Param(d.name, d.unit, "drag", None, d.start, d.lo, d.hi, d.start, 0.01))
    folders = []
    multi = len(data.folders) > 1
    for fi, fd in enumerate(data.folders):
        folders.append(folder_entry(fd))
    if "E" in free:
        e0 = float(data.folders[0].experiment.chain.E_Pa)
        params.append(Param("E", "Pa", "E", None, e0, 0.5 * e0, 2.0 * e0, e0, 1e-4))
    if "light_diameter" in free:
        with_light = [fi for fi, f in enumerate(folders) if f["light"].size]
        if not with_light:
            raise ValueError("--free light_diameter: no folder's chain has light beads (a monomer chain)")
        for fi in with_light:
            spec = folders[fi]["chainspec"]
            d0 = float(np.asarray(spec.diameters_mm, dtype=float)[folders[fi]["light"][0]])
            if not diameter_tol_mm > 0:
                raise ValueError(f"--diameter-tol-mm {diameter_tol_mm!r}: need > 0 (the prior's width, mm)")
            nm = f"light_diameter_mm[{folders[fi]['label']}]" if multi else "light_diameter_mm"
            params.append(Param(nm, "mm", "light_diameter", fi, d0, 0.9 * d0, 1.1 * d0, d0, 1e-5,
                                prior=(d0, float(diameter_tol_mm))))
    # traces and v0 groups (global group index over folders)
    groups, gbase = [], []
    for fi, fd in enumerate(data.folders):
        gbase.append(len(groups))
        for g in fd.groups:
            groups.append({"label": g["label"], "v0_m_s": g["v0_m_s"], "folder": fi})
    # one time offset per v0 group: the impact detection's bias depends on the trigger amplitude, so on v0
    for gi, g in enumerate(groups):
        params.append(Param(f"t_offset_s[{g['label']}]" if len(groups) > 1 else "t_offset_s", "s", "t_offset", gi,
                            0.0, -20e-6, 20e-6, 1e-6, 0.01))
    if "v0" in free:
        for gi, g in enumerate(groups):
            params.append(Param(f"v0_m_s[{g['label']}]", "m/s", "v0", gi, g["v0_m_s"], 0.5 * g["v0_m_s"],
                                2.0 * g["v0_m_s"], g["v0_m_s"], 1e-4))
    if "scale" in free:
        params.append(Param("scale", "dimensionless", "scale", None, 1.0, 0.5, 2.0, 1.0, 1e-4))
    n_tr = len(data.index)
    tr_folder = np.empty(n_tr, int)
    tr_particle = np.empty(n_tr, int)
    tr_group = np.empty(n_tr, int)
    tr_v0 = np.empty(n_tr)
    for j, (fi, ti) in enumerate(data.index):
        tr = data.folders[fi].traces[ti]
        tr_folder[j], tr_particle[j] = fi, tr["particle"]
        tr_group[j], tr_v0[j] = gbase[fi] + tr["group"], tr["v0"]
    return Problem(law, params, folders, data.t, data.d, data.w, data.trace, tr_folder, tr_particle, tr_group,
                   tr_v0, _grid(tr_v0, v0_grid_rel), groups)
