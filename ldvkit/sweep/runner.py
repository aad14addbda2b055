"""The sweep runner: points -> tasks on a ``concurrent.futures`` executor -> rows, checkpointed to OUT.

The engine schedules: a task is one simulation (a point, or every ``v0`` of an undamped point, served by
the Hertz rescaling) submitted to any :class:`concurrent.futures.Executor` -- a local process pool by
default, ``distributed.Client(...).get_executor()`` for a Dask cluster. This module keeps only the
task list: what is done (resumable from OUT), what failed, and a killed worker's lost tasks.
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import queue
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .._pool import process_pool
from . import metrics as _metrics
from . import outputs as _out
from .grid import PARAMETERS, GridError, SweepWarning, resolve_points

__all__ = ["run", "run_task", "warm_worker", "dask_executor", "describe_executor"]

#: Least seconds between checkpoints of OUT while a sweep runs (more when writing takes long: at most ~10 % of
#: the time); OUT is also written at the end, interruption included.
CHECKPOINT_S = 2.0


def warm_worker():
    """Load what a task needs once per process: ``sim.warmup()`` (numba cache) and the metrics' imports.

    Called in the parent before a fork-based pool starts (the workers inherit it) and on each Dask worker.
    """
    import sim

    from .. import analysis, surface  # noqa: F401  (light: scipy.signal and pyFFTW load only where used)
    sim.warmup()


def _trim(res, t_end):
    """A Result cut to ``t <= t_end`` (a view; nothing copied)."""
    import sim
    k = int(np.searchsorted(res.t, t_end * (1 + 1e-9), side="right"))
    if k >= res.n_t:
        return res
    out = sim.Result(res.t[:k], res.u[:, :k], res.v[:, :k], res.striker_u[:k], res.striker_v[:k], res.chain,
                     res.striker, dt=res.dt, method=res.method, sample_rate=res.sample_rate, damping=res.damping,
                     initial_gap=res.initial_gap, precompression=res.precompression)
    return out


def _scalar(x):
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x)


def _simulation_setup(ref):
    """(chain, striker, t_end, dt) of the one simulation of a task: the point's record length (default
    :func:`~ldvkit.sweep.metrics.default_t_end`) and step (at most 0.9 of the simulator's limit for the
    shortest contact, so small light beads are integrated finely enough)."""
    import sim
    chain = ref.chain()
    striker = ref.striker().resolved(chain)
    t_end = ref.t_end if ref.t_end is not None else _metrics.default_t_end(ref)
    dt = min(ref.dt, 0.9 * sim.DT_FRACTION * sim.contact_time(chain, striker))
    return chain, striker, t_end, dt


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
    import sim

    t0 = time.perf_counter()
    ref = dataclasses.replace(points[0], v0=float(ref_v0))
    try:
        # ref_v0 is the group's highest v0: a rescaled record (t ~ v0^-1/5) is never shorter than t_end
        chain, striker, t_end, dt = _simulation_setup(ref)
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


# --------------------------------------------------------------------------------------- executors
@contextlib.contextmanager
def dask_executor(scheduler="local", *, n_workers=None, processes=True, warmup=True, **cluster_options):
    """A Dask ``concurrent.futures`` executor: ``Client(...).get_executor()``.

    Parameters
    ----------
    scheduler : str
        ``"local"`` starts a :class:`distributed.LocalCluster` for the duration of the block;
        otherwise the address of a running scheduler (``"tcp://host:8786"``).
    n_workers : int, optional
        Workers of the local cluster (default: the CPUs); one thread each.
    processes : bool
        Local cluster workers as processes (default) or threads.
    warmup : bool
        Run :func:`warm_worker` on every worker first (numba cache and imports, once per worker).
    cluster_options
        Passed to :class:`distributed.LocalCluster`.

    Yields
    ------
    distributed.cfexecutor.ClientExecutor
        Tasks are submitted with ``pure=False``; a task whose worker dies is rescheduled by the scheduler
        (``distributed.scheduler.allowed-failures``, set to 1 for the local cluster: retried once). The local
        cluster also sets ``distributed.scheduler.worker-saturation`` to 1.0, so a worker holds one task at
        a time and its death costs only that task; configure a running scheduler the same way for the same
        behaviour (otherwise tasks queued on the dead worker count a failure too).
    """
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as e:                       # pragma: no cover - the [dask] extra is missing
        raise GridError('Dask is not installed; pip install "ldvkit[dask]"') from e
    if scheduler == "local":
        # one task in a worker at a time (worker-saturation 1.0): a worker that dies incriminates only its own
        # task, which the scheduler then retries once (allowed-failures 1) before reporting KilledWorker
        with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                              "distributed.scheduler.worker-saturation": 1.0}):
            n = n_workers or os.cpu_count() or 1
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=processes, dashboard_address=None,
                              **cluster_options) as cluster, Client(cluster) as client:
                if warmup:
                    client.run(warm_worker)
                yield client.get_executor(pure=False)
    else:
        with Client(scheduler) as client:
            if warmup:
                client.run(warm_worker)
            yield client.get_executor(pure=False)


def describe_executor(executor, jobs):
    """A JSON-ready description of the executor a sweep ran on."""
    if executor is None:
        return {"kind": "serial" if jobs == 1 else "process_pool", "workers": jobs}
    name = type(executor).__name__
    d = {"kind": f"{type(executor).__module__}.{name}"}
    client = getattr(executor, "_client", None)
    if client is not None:
        d["kind"] = "dask"
        with contextlib.suppress(Exception):
            d["scheduler"] = client.scheduler.address
            d["workers"] = len(client.scheduler_info()["workers"])
    elif hasattr(executor, "_max_workers"):
        d["workers"] = executor._max_workers
    return d


# --------------------------------------------------------------------------------------- the run
def _versions():
    import importlib.metadata as md
    out = {"python": sys.version.split()[0]}
    from .._version import __version__
    out["ldvkit"] = __version__
    for pkg in ("numpy", "numba", "scipy", "pandas", "dask", "distributed"):
        with contextlib.suppress(md.PackageNotFoundError):
            out[pkg] = md.version(pkg)
    return out


def _same(a, b):
    return _out._clean(a) == _out._clean(b)


class _Book:
    """The task list and what came back: rows by point index, arrays, checkpoints to OUT."""

    def __init__(self, points, metric_columns, out, info, progress):
        self.points = points
        self.rows = {}
        self.arrays = {}
        self.beads = {}                            # point index -> {column: [first, last]} (ok points)
        self.notes = {}                            # point index -> {column: why it is NaN} (ok points)
        self.columns = list(metric_columns)
        self.out = None if out is None else Path(out)
        self.info = info
        self.n_failed = 0
        self._last = 0.0
        self._interval = CHECKPOINT_S
        self.bar = None
        if progress:
            from tqdm import tqdm
            self.bar = tqdm(total=len(points), unit="point", desc="sweep", dynamic_ncols=True)

    def add(self, r):
        p = self.points[r["index"]]
        row = dict(p.params)
        bad = [k for k in r["values"] if k in PARAMETERS or k in ("status", "error", "wall_s")]
        if bad:
            r = dict(r, values={}, arrays={}, status="failed",
                     error=f"a metric returned the reserved column name {bad[0]!r}")
        row.update(r["values"])
        self.columns.extend(k for k in r["values"] if k not in self.columns)
        row.update(status=r["status"], error=r["error"], wall_s=float(r.get("wall_s", float("nan"))))
        self.rows[p.index] = row
        self.arrays[p.index] = r.get("arrays", {}) if r["status"] == "ok" else {}
        ok = r["status"] == "ok"
        self.beads[p.index] = dict(r.get("beads") or {}) if ok else {}
        self.notes[p.index] = dict(r.get("notes") or {}) if ok else {}
        if r["status"] != "ok":
            self.n_failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.n_failed, refresh=False)
        if "result" in r and self.out is not None:
            maps = self.out / "maps"
            maps.mkdir(parents=True, exist_ok=True)
            r["result"].save(maps / f"{p.index:06d}.h5")

    def frame(self, indices=None):
        import pandas as pd
        idx = sorted(self.rows) if indices is None else indices
        cols = list(PARAMETERS) + self.columns + ["status", "error", "wall_s"]
        recs = [{c: self.rows[i].get(c, np.nan) for c in cols} for i in idx]
        df = pd.DataFrame.from_records(recs, columns=cols)
        if "n_pulses" in df and df["n_pulses"].notna().all():
            df["n_pulses"] = df["n_pulses"].astype(int)
        df["n_beads"] = df["n_beads"].astype(int)
        return df

    def checkpoint(self, force=False, complete=False):
        if self.out is None or (not force and time.monotonic() - self._last < self._interval):
            return
        t0 = time.monotonic()
        self.out.mkdir(parents=True, exist_ok=True)
        # arrays first: a sweep.csv row (what resume trusts) never lacks its arrays in runs.h5
        _out.write_runs(self.out / _out.H5_NAME, self.rows, self.arrays)
        _out.write_csv(self.out / _out.CSV_NAME, self.frame())
        n_ok = sum(1 for r in self.rows.values() if r["status"] == "ok")
        self.info.update(n_points=len(self.points), n_done=len(self.rows), n_ok=n_ok,
                         n_failed=len(self.rows) - n_ok, complete=bool(complete),
                         columns=list(PARAMETERS) + self.columns + ["status", "error", "wall_s"],
                         metric_beads=_bead_groups(self.beads), notes=_notes_json(self.notes))
        _out.write_json(self.out / _out.JSON_NAME, self.info)
        self._last = time.monotonic()
        # at most ~10 % of the time goes to checkpoints, however large the sweep grows
        self._interval = max(CHECKPOINT_S, 10.0 * (self._last - t0))

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _bead_groups(beads):
    """``{column: [{"beads": [first, last], "points": [index, ...]}, ...]}``: the beads each column used, with
    the points that used them (one entry when every point used the same)."""
    groups = {}                                     # column -> {(first, last): [index, ...]} (insertion order)
    for i in sorted(beads):
        for col, rng in beads[i].items():
            groups.setdefault(col, {}).setdefault((int(rng[0]), int(rng[1])), []).append(int(i))
    return {col: [{"beads": list(rng), "points": pts} for rng, pts in g.items()] for col, g in groups.items()}


def _notes_json(notes):
    """``{"index": {column: reason}}`` for the ok points with a NaN metric."""
    return {str(i): dict(n) for i, n in sorted(notes.items()) if n}


def _resume(out, settings, points, book):
    """Take the finished ok rows of a previous run of the same sweep in OUT; refuse a different sweep."""
    out = Path(out)
    js = out / _out.JSON_NAME
    if not js.is_file():
        if (out / _out.CSV_NAME).exists():
            raise GridError(f"{out}: holds a sweep.csv but no sweep.json; not a resumable ldvkit sweep")
        return
    import json
    try:
        prev = json.loads(js.read_text(encoding="utf-8"))
    except ValueError as e:
        raise GridError(f"{js}: not valid JSON ({e}); remove it or use another -o") from e
    diff = [k for k in settings if not _same(prev.get("settings", {}).get(k), settings[k])]
    if diff:
        raise GridError(f"{out} holds a different sweep ({', '.join(diff)} differ); resume only runs the same "
                        "sweep: use another output folder")
    csv = out / _out.CSV_NAME
    if not csv.is_file():
        return
    frame = _out.read_csv(csv)
    arrays = {}
    h5 = out / _out.H5_NAME
    if h5.is_file():
        try:
            keys, by_row = _out._read_h5(h5)
        except (OSError, ValueError) as e:
            raise GridError(f"{h5}: cannot be read ({e}); remove it or use another output folder") from e
        arrays = {keys[r]: a for r, a in by_row.items()}
    index_of = {_out.param_key(p.params): p.index for p in points}
    prev_beads = {}                                 # the same sweep (settings and grid checked above): the
    for col, gs in (prev.get("metric_beads") or {}).items():     # same point indices as when it was written
        for g in gs:
            for i in g["points"]:
                prev_beads.setdefault(int(i), {})[col] = list(g["beads"])
    for c in frame.columns:
        if c not in PARAMETERS and c not in ("status", "error", "wall_s") and c not in book.columns:
            book.columns.append(c)
    for rec in frame.to_dict("records"):
        key = _out.param_key(rec)
        i = index_of.get(key)
        if i is None or rec["status"] != "ok":
            continue                                # failed points are run again
        rec["n_beads"] = int(rec["n_beads"])
        book.rows[i] = rec
        book.arrays[i] = arrays.get(key, {})
        book.beads[i] = prev_beads.get(i, {})
        book.notes[i] = dict((prev.get("notes") or {}).get(str(i), {}))
    if book.bar is not None:
        book.bar.update(len(book.rows))


def _tasks(points, todo):
    """Group the points to compute into tasks: one simulation per undamped point's v0 axis."""
    groups = {}
    for p in points:
        groups.setdefault(p.group_key() if p.damping == 0 else ("damped", p.index), []).append(p)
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


_WHAT = {"speed_m_s": "pass 80 % of the chain", "width_particles": "pass 3/4 of the chain",
         "n_pulses": "count the train at 3/4 of the chain until the wall reflection", "E_lead": "pass its particles"}


def _warn_short_record(points, names):
    """A :class:`SweepWarning` per metric, before anything runs, when the record is certainly too short for it
    at some points (:func:`~ldvkit.sweep.metrics.record_needs`; checked at the slowest point of each ``v0``
    axis, whose record every point of the axis is limited to)."""
    groups = {}
    for p in points:
        groups.setdefault(p.group_key() if p.damping == 0 else ("damped", p.index), []).append(p)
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


def _cost(task):
    """Estimated work of a task, for the submission order: integration steps x bodies (the RK4 kernel's
    work), from the step and record length :func:`run_task` uses (:func:`_simulation_setup`); 0 where the
    point cannot be built (it fails fast in the worker)."""
    points, ref_v0 = task
    try:
        chain, _, t_end, dt = _simulation_setup(dataclasses.replace(points[0], v0=float(ref_v0)))
        return float(t_end / dt * (chain.n_beads + 1))
    except Exception:                               # noqa: BLE001 - only an ordering hint
        return 0.0


def _longest_first(tasks):
    """Tasks sorted by decreasing estimated cost (stable): on a pool, the classic longest-processing-time
    rule, so one long point does not start last and leave the other workers idle at the end.  Rows are
    keyed by point index, so the order of submission changes nothing in the results."""
    if len(tasks) < 2:
        return list(tasks)
    cost = [_cost(t) for t in tasks]
    return [tasks[i] for i in sorted(range(len(tasks)), key=lambda i: -cost[i])]


def _failed_rows(task, message):
    return [dict(index=p.index, values={}, arrays={}, status="failed", error=message, wall_s=float("nan"))
            for p in task[0]]


def _as_completed(futs, book):
    """Yield futures as they complete (O(1) each, via done-callbacks), checkpointing at least every 2 s."""
    done = queue.SimpleQueue()
    for f in futs:
        f.add_done_callback(done.put)
    for _ in range(len(futs)):
        while True:
            try:
                f = done.get(timeout=CHECKPOINT_S)
                break
            except queue.Empty:
                book.checkpoint()
        yield f
        book.checkpoint()


def _run_own_pool(tasks, mspec, store_maps, jobs, book):
    """Run tasks on local process pools; a pool broken by a dead worker is replaced, its lost tasks retried."""
    from concurrent.futures.process import BrokenProcessPool
    warm_worker()
    todo = list(range(len(tasks)))
    while todo:
        pool = process_pool(jobs)
        lost = []
        try:
            futs = {pool.submit(run_task, tasks[t][0], mspec, tasks[t][1], store_maps): t for t in todo}
            order = {t: k for k, t in enumerate(todo)}
            for f in _as_completed(futs, book):
                t = futs[f]
                try:
                    rows = f.result()
                except BrokenProcessPool:
                    lost.append(t)
                    continue
                except Exception as e:
                    rows = _failed_rows(tasks[t], f"{type(e).__name__}: {e}")
                for r in rows:
                    book.add(r)
        except BaseException:                   # Ctrl-C: drop what is queued, do not wait for the workers
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=not lost, cancel_futures=True)
        if not lost:
            break
        # the pool hands tasks to its workers in submission order: the first jobs + 1 lost tasks are the
        # ones that were in a worker (or its call queue) when one died; run each alone once more, the rest
        # goes back to a fresh pool
        lost.sort(key=order.get)
        suspects, todo = lost[:jobs + 1], lost[jobs + 1:]
        for t in suspects:
            with process_pool(1) as solo:
                try:
                    rows = solo.submit(run_task, tasks[t][0], mspec, tasks[t][1], store_maps).result()
                except BrokenProcessPool:
                    rows = _failed_rows(tasks[t], "worker process died while computing this point "
                                                  "(killed or crashed; retried once)")
                except Exception as e:
                    rows = _failed_rows(tasks[t], f"{type(e).__name__}: {e}")
            for r in rows:
                book.add(r)
            book.checkpoint()


def _submitter(executor):
    """``submit(fn, *args)`` for `executor`: a Dask ``ClientExecutor``'s own client, else ``executor.submit``.

    Dask's ``ClientExecutor`` hands a task's outcome to its ``concurrent.futures`` future by reading the Dask
    future's status *after* awaiting its result (``distributed.cfexecutor._cascade_future``); when the
    scheduler reports the result lost in between (its worker stopped just after the result was fetched:
    ``lost-data``), the status is ``"lost"`` and the result itself is unpacked as an exception triple
    ``typ, exc, tb = result``: a one-point task's rows (a list of one dict) fail with "not enough values to
    unpack (expected 3, got 1)". The client's own futures have no such step: ``Future.result()`` returns the
    data or raises the task's error, and waits for a lost result to be recomputed.
    """
    client = _dask_client(executor)
    if client is not None:
        kwargs = dict(getattr(executor, "_kwargs", {}) or {})
        return lambda fn, *args: client.submit(fn, *args, **kwargs)
    return executor.submit


def _dask_client(executor):
    """The ``distributed.Client`` of a Dask ``ClientExecutor``, else None."""
    client = getattr(executor, "_client", None)
    return client if client is not None and type(executor).__module__.startswith("distributed") else None


def _run_executor(tasks, mspec, store_maps, executor, book):
    submit = _submitter(executor)
    futs = {submit(run_task, t[0], mspec, t[1], store_maps): k for k, t in enumerate(tasks)}
    try:
        for f in _as_completed(futs, book):
            k = futs[f]
            try:
                rows = f.result()
            except Exception as e:                   # dask's KilledWorker (retries spent) included
                name = type(e).__name__
                msg = f"{name}: {e}"
                if name == "KilledWorker":
                    msg = f"worker process died while computing this point (retries spent): {msg}"
                rows = _failed_rows(tasks[k], msg)
            for r in rows:
                book.add(r)
    finally:
        left = [f for f in futs if not f.done()]     # (a finished Dask future's cancel is a scheduler round trip)
        client = _dask_client(executor)
        if left and client is not None:
            client.cancel(left)                      # one message for all of them
        else:
            for f in left:
                f.cancel()


def run(grid, *, case="R1", n_beads=300, t_end=None, v0=0.94, damping=0.0, energy_at=(40, 80), metrics=None,
        executor=None, jobs=None, out=None, progress=False, sample_rate=250e3, dt=1e-7, method="rk4",
        store_maps=False, command=None):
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
        from .grid import parse_grid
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
    info = dict(grid=grid, settings=settings, command=command, versions=_versions(),
                executor=describe_executor(executor, jobs), started=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    book = _Book(points, columns, out, info, progress)
    try:
        if out is not None:
            if Path(out).exists() and not Path(out).is_dir():
                raise GridError(f"{out} exists and is not a folder")
            _resume(out, settings, points, book)
        todo = {p.index for p in points} - set(book.rows)
        info["n_run"] = len(todo)             # points computed by this call (0: a finished sweep resumed)
        tasks = _tasks(points, todo)
        if executor is not None or (jobs > 1 and len(tasks) > 1):
            tasks = _longest_first(tasks)
        completed = False
        try:
            if executor is not None:
                _run_executor(tasks, mspec, store_maps, executor, book)
            elif jobs == 1 or len(tasks) <= 1:
                if tasks:
                    warm_worker()
                for t in tasks:
                    for r in run_task(t[0], mspec, t[1], store_maps):
                        book.add(r)
                    book.checkpoint()
            else:
                _run_own_pool(tasks, mspec, store_maps, min(jobs, len(tasks)), book)
            completed = True
        finally:
            info["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            book.checkpoint(force=True, complete=completed and len(book.rows) == len(points))
    finally:
        book.close()
    info.update(metric_beads=_bead_groups(book.beads), notes=_notes_json(book.notes))
    df = book.frame(list(range(len(points))))
    df.attrs["arrays"] = {i: book.arrays.get(i, {}) for i in range(len(points))}
    df.attrs["info"] = info
    return df
