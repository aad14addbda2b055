"""The sweep runner: points -> tasks on an executor -> rows in a results book, checkpointed to OUT.

:func:`run` checks the grid and settings, resumes what OUT already holds (:mod:`.book`), groups the points
still to compute into tasks (:mod:`.tasks`: one simulation per undamped ``v0`` axis) and runs them in this
process, on the local process pool or on a caller's executor such as a Dask cluster (:mod:`.executors`).
``run_task``, ``warm_worker``, ``dask_executor`` and ``describe_executor`` are importable from here as before.
"""
from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import numpy as np

from .. import defaults as _dflt
from . import metrics as _metrics
from .book import Book, bead_groups, notes_json, resume, versions
from .executors import dask_executor, describe_executor, run_executor, run_pool, run_serial
from .grid import GridError, SweepWarning, parse_grid, resolve_points
from .tasks import axis_key, longest_first, make_tasks, run_task, warm_worker

__all__ = ["run", "run_task", "warm_worker", "dask_executor", "describe_executor"]


_WHAT = {"speed_m_s": "pass 80 % of the chain", "width_particles": "pass 3/4 of the chain",
         "n_pulses": "count the train at 3/4 of the chain until the wall reflection", "E_lead": "pass its particles"}


def _warn_short_record(points, names):
    """A :class:`SweepWarning` per metric, before anything runs, when the record is certainly too short for it
    at some points (:func:`~ldvkit.sweep.metrics.record_needs`; checked at the slowest point of each ``v0``
    axis, whose record every point of the axis is limited to)."""
    groups = {}
    for p in points:
        groups.setdefault(axis_key(p), []).append(p)
    short = {}
    for g in groups.values():
        slow = min(g, key=lambda q: q.v0)
        try:
            needs = _metrics.record_needs(slow, names)
        except Exception:                           # noqa: BLE001 - only a warning; the point fails in its task
            continue
        for name, need in needs.items():
            if slow.t_end < need:
                s = short.setdefault(name, [0, slow, need])
                s[0] += len(g)
                if need / slow.t_end > s[2] / s[1].t_end:
                    s[1:] = [slow, need]
    for name, (count, p, need) in short.items():
        where = ", ".join(f"{k}={v:g}" for k, v in p.params.items())
        then = {"n_pulses": "give NaN", "E_lead": "give NaN for the particles not passed"}.get(
            name, "use fewer beads (the same along each v0 axis: metric_beads in sweep.json) or give NaN")
        warnings.warn(f"t_end = {p.t_end:.4g} s is too short for {name} at {count} of {len(points)} points: the "
                      f"leading pulse needs more than {need:.3g} s (estimated) to {_WHAT[name]} at {where}; those "
                      f"points {then} (the reason in sweep.json's notes)", SweepWarning, stacklevel=3)


def run(grid, *, case="R1", n_beads=_dflt.N_BEADS, t_end=None, v0=_dflt.V0_M_S, damping=0.0,
        energy_at=_dflt.SWEEP_ENERGY_AT, metrics=None, executor=None, jobs=None, out=None, progress=False,
        sample_rate=_dflt.SWEEP_SAMPLE_RATE_HZ, dt=_dflt.DT_S, method=_dflt.METHOD, store_maps=False, command=None):
    """Run a parameter sweep of struck diatomic chains and return one row per point.

    Each point is a chain of alternating heavy/light chrome-steel beads (heavy first, wall at the far
    end) struck at bead 1; its metrics are computed in the worker from the :class:`sim.Result` and only
    they (and small arrays) come back. A ``v0`` axis costs one simulation per other point: every impact
    velocity is served by the exact Hertz rescaling (:meth:`sim.Result.rescale`).

    Parameters
    ----------
    grid : dict of {str: sequence of float} or sequence of str
        ``{name: values}`` or ``["NAME=VALUES", ...]`` (VALUES ``a:b:n`` or ``x,y,z``); the points are the
        full product, first name slowest. Names: ``mass_ratio`` (m/M), ``light_diameter_mm``,
        ``striker_mass_ratio`` (M0/M), ``v0`` (m/s), ``n_beads``, ``damping`` (N s/m per contact).
    case : {"AR1", "R1", "AR2", "R2"}
        Paper chain giving the heavy (and, unless swept, light) bead diameter.
    n_beads, v0, damping : int, float (m/s), float (N s/m)
        Values where the grid does not sweep them (default 300 beads, 0.94 m/s, undamped).
    t_end : float, s, optional
        Record length; default per point ``1.6 L / V`` (chain length over Nesterenko's speed at the
        striker's Hertz peak force, :func:`ldvkit.sweep.metrics.default_t_end`), long enough for the
        pulse to cross the chain, short of the wall reflection disturbing the metrics.
    energy_at : sequence of int
        Particles P of the ``E_lead_p{P}`` columns (default 40, 80).
    metrics : sequence of str or callable, optional
        Names in :data:`ldvkit.sweep.METRICS` and/or module-level functions ``f(result, point) -> dict``
        (scalars become columns, arrays go to ``runs.h5``). Default: every built-in metric.
    executor : concurrent.futures.Executor, optional
        Where tasks run (not shut down here), e.g. ``distributed.Client(...).get_executor()``.
        Default: a local process pool (``sim.warmup()`` first) of `jobs` workers.
    jobs : int, optional
        Workers of the default pool (default: the CPUs); 1 runs every point in this process.
    out : str or os.PathLike, optional
        Folder for ``sweep.csv``, ``sweep.json`` and ``runs.h5`` (checkpointed atomically every 2 s and
        at the end, interruption included). A folder holding the same sweep is resumed: its ok points
        are not computed again (failed ones are); a different sweep there is refused.
    progress : bool
        A tqdm bar (points done, failed, ETA).
    sample_rate, dt : float, Hz and s
        Stored sample rate (default 250 kHz: 4 us, a few percent of a solitary wave's passage, with
        parabolic peak refinement; not the 1 MHz of full maps) and integration step (default 1e-7 s,
        lowered to 1/55 of the contact time for small light beads).
    method : str
        ``sim.simulate`` integrator (default ``"rk4"``).
    store_maps : bool
        Also save each point's whole result as ``OUT/maps/NNNNNN.h5`` (``sim.Result.save``; big).
    command : str, optional
        Recorded in ``sweep.json`` (the CLI passes its command line).

    Returns
    -------
    pandas.DataFrame
        One row per point, grid order: the six parameters, the metric columns, ``status`` ("ok" or
        "failed"), ``error`` ("" when ok), ``wall_s`` (worker seconds for the point: its share of the
        simulation plus its metrics). ``frame.attrs["arrays"]`` maps each row to its arrays
        (``peak_forces_N``, N), ``frame.attrs["info"]`` is what ``sweep.json`` holds.

    Raises
    ------
    GridError
        (a ``ValueError``) before anything runs, for a grid or setting that cannot be valid.
    KeyboardInterrupt
        After writing the points finished so far to OUT.

    Notes
    -----
    A point whose simulation or metric raises is recorded as failed with its error; the rest goes on.
    A worker of the default pool that dies (killed, crashed) breaks the pool: it is replaced, and the
    tasks that were in a worker are run once more, each alone, so the point that killed it fails and the
    others are kept. On Dask the scheduler retries a task whose worker died (``allowed-failures``).

    Examples
    --------
    The leading pulse keeps its energy in an anti-resonant chain (AR1) and loses it in a resonant one
    (R1, mass ratio 0.59):

    >>> from ldvkit import sweep
    >>> df = sweep.run({"mass_ratio": [1.0, 0.59]}, n_beads=60, energy_at=[10, 40], jobs=1)
    >>> [round(x, 2) for x in df["E_lead_p40"] / df["E_lead_p10"]]
    [1.0, 0.46]
    >>> list(df["status"])
    ['ok', 'ok']
    """
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1):
        raise GridError(f"jobs={jobs!r}; need an integer >= 1")
    if isinstance(grid, dict):
        grid = {str(k): [float(x) for x in np.atleast_1d(v)] for k, v in grid.items()}
    try:
        mspec = _metrics.resolve_metrics(metrics)
    except ValueError as e:
        raise GridError(str(e)) from e
    if all(isinstance(m, str) for m in ([metrics] if isinstance(metrics, str) else metrics or ["E_lead"])) \
            and "E_lead" not in [n for n, _ in mspec]:
        energy_at = ()                          # no E_lead column: the particles P are not needed (nor checked)
    points = resolve_points(grid, case=case, n_beads=n_beads, v0=v0, damping=damping, t_end=t_end,
                            energy_at=energy_at, sample_rate=sample_rate, dt=dt, method=method)
    if not isinstance(grid, dict):
        grid = parse_grid(grid)
    known = {"energy_error": ["energy_error"], "E_lead": [f"E_lead_p{p}" for p in points[0].energy_at],
             "speed_m_s": ["speed_m_s"], "width_particles": ["width_particles"], "n_pulses": ["n_pulses"]}
    columns = [c for name, fn in mspec if _metrics.METRICS.get(name) is fn for c in known.get(name, [])]
    if t_end is not None:
        _warn_short_record(points, [name for name, fn in mspec if _metrics.METRICS.get(name) is fn])
    jobs = int(jobs) if jobs is not None else (os.cpu_count() or 1)
    settings = dict(case=points[0].case, n_beads=int(n_beads), t_end=t_end, v0=float(v0), damping=float(damping),
                    energy_at=list(points[0].energy_at), metrics=[n for n, _ in mspec], sample_rate=float(sample_rate),
                    dt=float(dt), method=str(method), grid=grid)
    info = dict(grid=grid, settings=settings, command=command, versions=versions(),
                executor=describe_executor(executor, jobs), started=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    book = Book(points, columns, out, info, progress)
    try:
        if out is not None:
            if Path(out).exists() and not Path(out).is_dir():
                raise GridError(f"{out} exists and is not a folder")
            resume(out, settings, points, book)
        todo = {p.index for p in points} - set(book.rows)
        info["n_run"] = len(todo)             # points computed by this call (0: a finished sweep resumed)
        tasks = make_tasks(points, todo)
        if executor is not None or (jobs > 1 and len(tasks) > 1):
            tasks = longest_first(tasks)
        completed = False
        try:
            if executor is not None:
                run_executor(tasks, mspec, store_maps, executor, book)
            elif jobs == 1 or len(tasks) <= 1:
                if tasks:
                    warm_worker()             # every kernel, as before: no point's wall_s holds the cache load
                run_serial(tasks, mspec, store_maps, book)
            else:
                warm_worker([p for t in tasks for p in t[0]])     # the pool's forked workers inherit the kernels
                run_pool(tasks, mspec, store_maps, min(jobs, len(tasks)), book)
            completed = True
        finally:
            info["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            book.checkpoint(force=True, complete=completed and len(book.rows) == len(points))
    finally:
        book.close()
    info.update(metric_beads=bead_groups(book.beads), notes=notes_json(book.notes))
    df = book.frame(list(range(len(points))))
    df.attrs["arrays"] = {i: book.arrays.get(i, {}) for i in range(len(points))}
    df.attrs["info"] = info
    return df
