"""Where a sweep's tasks run: in this process, on the local process pool, or on any ``concurrent.futures``
executor (a Dask cluster: :func:`dask_executor`).

Each runner takes the tasks (:func:`~ldvkit.sweep.tasks.make_tasks`) and a results book
(:class:`~ldvkit.sweep.book.Book`) and hands the book every row as it comes back, checkpointing OUT between
results. A task whose worker dies is not lost: the local pool is replaced and the tasks that were in a worker
run once more, each alone (the one that killed its worker then fails alone); on Dask the scheduler retries it.
"""
from __future__ import annotations

import contextlib
import os
import queue
from concurrent.futures.process import BrokenProcessPool

from .._pool import use_pool
from .book import CHECKPOINT_S
from .grid import GridError
from .tasks import failed_rows, run_task, warm_worker

__all__ = ["run_serial", "run_pool", "run_executor", "dask_executor", "describe_executor"]

#: The error of a point whose worker process died twice (the pool's retry spent).
DIED = "worker process died while computing this point (killed or crashed; retried once)"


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


def run_serial(tasks, mspec, store_maps, book):
    """Run every task in this process, in order."""
    for t in tasks:
        for r in run_task(t[0], mspec, t[1], store_maps):
            book.add(r)
        book.checkpoint()


def run_pool(tasks, mspec, store_maps, jobs, book):
    """Run tasks on local process pools (:func:`ldvkit._pool.use_pool`: forked from this process, so warm it
    first); a pool broken by a dead worker is replaced and its lost tasks retried."""
    todo = list(range(len(tasks)))
    while todo:
        lost = []
        order = {t: k for k, t in enumerate(todo)}
        with use_pool(jobs) as pool:
            futs = {}
            for k, t in enumerate(todo):
                try:
                    futs[pool.submit(run_task, tasks[t][0], mspec, tasks[t][1], store_maps)] = t
                except BrokenProcessPool:       # a worker died while the tasks were handed out: the rest never
                    lost.extend(todo[k:])       # reached one (they sort after the submitted ones, below)
                    break
            for f in _as_completed(futs, book):
                t = futs[f]
                try:
                    rows = f.result()
                except BrokenProcessPool:
                    lost.append(t)
                    continue
                except Exception as e:
                    rows = failed_rows(tasks[t], f"{type(e).__name__}: {e}")
                for r in rows:
                    book.add(r)
        if not lost:
            break
        # the pool hands tasks to its workers in submission order: the first jobs + 1 lost tasks are the
        # ones that were in a worker (or its call queue) when one died; run each alone once more, the rest
        # goes back to a fresh pool
        lost.sort(key=order.get)
        suspects, todo = lost[:jobs + 1], lost[jobs + 1:]
        for t in suspects:
            with use_pool(1) as solo:
                try:
                    rows = solo.submit(run_task, tasks[t][0], mspec, tasks[t][1], store_maps).result()
                except BrokenProcessPool:
                    rows = failed_rows(tasks[t], DIED)
                except Exception as e:
                    rows = failed_rows(tasks[t], f"{type(e).__name__}: {e}")
            for r in rows:
                book.add(r)
            book.checkpoint()


def _dask_client(executor):
    """The ``distributed.Client`` of a Dask ``ClientExecutor``, else None."""
    client = getattr(executor, "_client", None)
    return client if client is not None and type(executor).__module__.startswith("distributed") else None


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


def run_executor(tasks, mspec, store_maps, executor, book):
    """Run tasks on a caller's ``concurrent.futures`` executor (not shut down here); a task that raises, or
    whose worker died beyond the scheduler's retries (Dask's ``KilledWorker``), fails its points."""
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
                rows = failed_rows(tasks[k], msg)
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
        Run :func:`~ldvkit.sweep.tasks.warm_worker` on every worker first (numba cache and imports, once per
        worker).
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
        import dask  # lazy: the optional [dask] extra, only for a Dask executor
        from distributed import Client, LocalCluster  # lazy: as dask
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
