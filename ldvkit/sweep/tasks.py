"""Sweep tasks: what a worker runs for one simulation, and how the points are grouped into tasks.

A task is one simulation -- one point, or every ``v0`` of an undamped point, served from the simulation at
the axis's highest ``v0`` by the exact Hertz rescaling (:meth:`sim.Result.rescale`) -- and the metrics of
each of its points. :func:`run_task` is what an executor runs (module-level, so it pickles); it returns
plain rows (scalars and small arrays), never the simulation unless asked. :func:`make_tasks` groups the
points still to compute, :func:`longest_first` orders the tasks for a pool (:func:`task_cost`).
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

import sim

from .. import analysis, surface  # noqa: F401  (what the metrics use: loaded once per worker, by warm_worker's import)
from . import metrics as _metrics

__all__ = ["warm_worker", "run_task", "simulation_setup", "make_tasks", "axis_key", "task_cost", "longest_first",
           "failed_rows"]


def warm_worker(points=None):
    """Load what a task needs once per process: the numba kernels (from their cache) and the metrics' imports.

    Called in the parent before a fork-based pool starts (the workers inherit it) and on each Dask worker.

    Parameters
    ----------
    points : sequence of Point, optional
        Warm only the integrators these points use (their ``method``, damped or not) and the energy
        kernel; default every kernel (``sim.warmup()``).
    """
    if points is None:
        sim.warmup()
        return
    chain = sim.paper_chain("R1", 4)
    for method, damped in sorted({(p.method, p.damping > 0) for p in points}):
        sim.simulate(chain, t_end=2e-6, method=method, dt=1e-7, damping=1.0 if damped else None).total_energy()


def _trim(res, t_end):
    """A Result cut to ``t <= t_end`` (a view; nothing copied)."""
    k = int(np.searchsorted(res.t, t_end * (1 + 1e-9), side="right"))
    if k >= res.n_t:
        return res
    return res.view(samples=slice(0, k))


def _scalar(x):
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x)


def simulation_setup(ref):
    """(chain, striker, t_end, dt) of the one simulation of a task: the point's record length (default
    :func:`~ldvkit.sweep.metrics.default_t_end`) and step (at most 0.9 of the simulator's limit for the
    shortest contact, so small light beads are integrated finely enough)."""
    chain = ref.chain()
    striker = ref.striker().resolved(chain)
    t_end = ref.t_end if ref.t_end is not None else _metrics.default_t_end(ref, chain=chain)
    dt = min(ref.dt, 0.9 * sim.DT_FRACTION * sim.contact_time(chain, striker))
    return chain, striker, t_end, dt


def failed_rows(task, message):
    """The rows of a task that did not come back (its worker died, its executor failed): each point failed."""
    return [dict(index=p.index, values={}, arrays={}, status="failed", error=message, wall_s=float("nan"))
            for p in task[0]]


def run_task(points, metrics, ref_v0, store_maps=False):
    """Simulate one point (or the ``v0`` axis of one undamped point) and compute its metrics.

    This is the function the executor runs (module-level, so it pickles). ``sim`` does the physics.

    Parameters
    ----------
    points : list of Point
        Points that differ only in ``v0`` (one point when damped).
    metrics : list of (str, callable)
    ref_v0 : float, m/s
        The impact velocity simulated; every point is served from it by ``Result.rescale``.
    store_maps : bool
        Also return each point's :class:`sim.Result` (big: the whole sampled motion).

    Returns
    -------
    list of dict
        One per point: ``index``, ``values`` (scalars), ``arrays``, ``status``, ``error``, ``wall_s``,
        ``beads`` (``{column: [first, last]}``: the beads each metric used) and ``notes`` (``{column: reason}``
        for each NaN a metric explained), and ``result`` with `store_maps`.
    """
    t0 = time.perf_counter()
    ref = dataclasses.replace(points[0], v0=float(ref_v0))
    try:
        # ref_v0 is the group's highest v0: a rescaled record (t ~ v0^-1/5) is never shorter than t_end
        chain, striker, t_end, dt = simulation_setup(ref)
        res = sim.simulate(chain, t_end, striker, dt=dt, sample_rate=ref.sample_rate, method=ref.method,
                           damping=ref.damping if ref.damping > 0 else None)
    except Exception as e:                          # the simulation failed: every point of the task fails
        wall = (time.perf_counter() - t0) / len(points)
        return [dict(index=p.index, values={}, arrays={}, status="failed", error=f"{type(e).__name__}: {e}",
                     wall_s=wall) for p in points]
    t_sim = (time.perf_counter() - t0) / len(points)
    rows = []
    donor = None                                   # a whole-record result whose covariant metrics are known
    for p in sorted(points, key=lambda q: q.v0 != ref.v0):       # the simulated v0 first
        t1 = time.perf_counter()
        row = dict(index=p.index, values={}, arrays={}, status="ok", error="", beads={}, notes={})
        try:
            if p.v0 == ref.v0:
                r = res
                pe = dataclasses.replace(p, t_end=t_end, dt=res.dt)
                donor = res
            else:
                f = sim.hertz_factors(p.v0, ref.v0)
                whole = res.rescale(p.v0)
                te = (p.t_end if p.t_end is not None else t_end * f.t)
                r = _trim(whole, te)
                pe = dataclasses.replace(p, t_end=te, dt=r.dt, sample_rate=r.sample_rate)
                if r is whole:
                    if donor is not None:
                        _metrics.share_rescaled(donor, r, sim.hertz_factors(p.v0, donor.v0))
                    else:
                        donor = r
            for name, fn in metrics:
                out = fn(r, pe)
                if not isinstance(out, dict):
                    raise TypeError(f"metric {name} returned {type(out).__name__}; need a dict")
                out = dict(out)
                row["beads"].update(out.pop(_metrics.BEADS_KEY, None) or {})   # what each column used
                row["notes"].update(out.pop(_metrics.NOTES_KEY, None) or {})   # why a column is NaN
                for k, v in out.items():
                    if np.ndim(v) == 0:
                        row["values"][k] = _scalar(v)
                    else:
                        row["arrays"][k] = np.asarray(v)
            if store_maps:
                row["result"] = r
        except Exception as e:
            row.update(values={}, arrays={}, status="failed", error=f"{type(e).__name__}: {e}", beads={}, notes={})
        row["wall_s"] = t_sim + time.perf_counter() - t1
        rows.append(row)
    return sorted(rows, key=lambda q: q["index"])


def make_tasks(points, todo):
    """Group the points to compute into tasks ``(points, ref_v0)``: one simulation per undamped point's v0 axis.

    Parameters
    ----------
    points : list of Point
        Every point of the sweep (the axes are grouped over all of them, done or not).
    todo : set of int
        Indices of the points still to compute.
    """
    groups = {}
    for p in points:
        groups.setdefault(axis_key(p), []).append(p)
    tasks = []
    for g in groups.values():
        ref_v0 = max(p.v0 for p in g)            # the same reference, whatever is left to do
        v0_min = min(p.v0 for p in g)
        # an explicit t_end is the same at every v0, but the pulse goes less far at a lower v0 (t ~ v0^-1/5):
        # every point's metrics use only the part of the record that the slowest point of the axis covers,
        # at the point's own time scale, so the axis uses the same beads (with the default t_end, which
        # scales like v0^-1/5 itself, that is every point's whole record)
        left = [p if p.t_end is None else dataclasses.replace(p, horizon=p.t_end * (v0_min / p.v0) ** 0.2)
                for p in g if p.index in todo]
        if left:
            tasks.append((left, ref_v0))
    return tasks


def axis_key(point):
    """Points with equal keys share one simulation: an undamped point's ``v0`` axis (a damped point is alone)."""
    return point.group_key() if point.damping == 0 else ("damped", point.index)


def task_cost(task):
    """Estimated work of a task, for the submission order: integration steps x bodies (the RK4 kernel's
    work), from the step and record length :func:`run_task` uses (:func:`simulation_setup`); 0 where the
    point cannot be built (it fails fast in the worker)."""
    points, ref_v0 = task
    try:
        chain, _, t_end, dt = simulation_setup(dataclasses.replace(points[0], v0=float(ref_v0)))
        return float(t_end / dt * (chain.n_beads + 1))
    except Exception:                               # noqa: BLE001 - only an ordering hint
        return 0.0


def longest_first(tasks):
    """Tasks sorted by decreasing estimated cost (stable): on a pool, the classic longest-processing-time
    rule, so one long point does not start last and leave the other workers idle at the end.  Rows are
    keyed by point index, so the order of submission changes nothing in the results."""
    if len(tasks) < 2:
        return list(tasks)
    cost = [task_cost(t) for t in tasks]
    return [tasks[i] for i in sorted(range(len(tasks)), key=lambda i: -cost[i])]
