"""The one local process pool of ldvkit (``report``, ``sweep``, ``paper``, the alignment stage): workers that end
when their parent dies.

A :class:`concurrent.futures.ProcessPoolExecutor` worker sleeps on its task queue; when the parent process is
killed (SIGKILL, an out-of-memory kill, a cluster job's time limit) nothing wakes it: with the fork start method
every worker holds the queue's other end, so none of them ever reads end-of-file, and they stay alive holding
their memory.  Every worker of :func:`process_pool` therefore watches its parent from its initializer:

- on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (through ctypes): the kernel kills the worker the moment the
  *thread* that started it ends, so it is set only for a worker started from its parent's main thread (which
  lives as long as the process; a fork records which thread forked);
- everywhere, a daemon thread polls ``os.getppid()`` every :data:`POLL_S` seconds and ends the worker
  (``os._exit``) once the parent it started with is gone (the worker was re-parented).  A worker running
  compiled code that holds the GIL ends when that call returns.

A worker whose parent died before the initializer ran ends at once.

:func:`use_pool` is the one way the commands take a pool for a block of work: a caller's executor as it is, or a
process pool of their own, shut down when the block ends (without waiting for its workers when the block raises:
a Ctrl-C does not wait for the tasks already running). :class:`Helper` is one forked process of the same kind
(it watches its parent too) that prepares something now, while this process does other work, and runs one call
on it later: ``ldvkit sweep`` imports matplotlib in one while it loads the simulator, and draws sweep.png there.
"""
from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["process_pool", "use_pool", "Helper", "pool_context", "watch_parent", "POLL_S"]

#: Seconds between two checks of the parent by a worker's watchdog thread.
POLL_S = 0.5

_PR_SET_PDEATHSIG = 1

#: (pid, forked from the main thread) of the last fork this process made: the child reads its parent's value.
_FORKED_BY: tuple[int, bool] | None = None


def _note_fork():
    global _FORKED_BY
    _FORKED_BY = (os.getpid(), threading.current_thread() is threading.main_thread())


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_note_fork)


def pool_context(fork: bool = True):
    """The multiprocessing context of the pools: fork where the platform has it (workers inherit the parent's
    imports, numba cache and matplotlib: they start in milliseconds) when `fork`, else the platform default."""
    if fork and os.name == "posix" and "fork" in mp.get_all_start_methods():
        return mp.get_context("fork")
    return None


def process_pool(max_workers: int, *, fork: bool = True):
    """A :class:`~concurrent.futures.ProcessPoolExecutor` of `max_workers` workers that end when this process dies.

    Parameters
    ----------
    max_workers : int
        Worker processes.
    fork : bool
        Use the fork start method where available (:func:`pool_context`); False: the platform default.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        Its workers run :func:`watch_parent` first (see the module notes).
    """
    in_main = threading.current_thread() is threading.main_thread()
    return ProcessPoolExecutor(max_workers=max_workers, mp_context=pool_context(fork), initializer=watch_parent,
                               initargs=(os.getpid(), in_main))


@contextlib.contextmanager
def use_pool(jobs: int, executor=None, *, fork: bool = True):
    """`executor` when one is given, else a :func:`process_pool` of `jobs` workers for the duration of the block.

    Parameters
    ----------
    jobs : int
        Workers of the pool started when `executor` is None.
    executor : concurrent.futures.Executor, optional
        A caller's executor (a pool it shares between stages, a Dask ``ClientExecutor``): yielded as it is and
        left running (its owner shuts it down).
    fork : bool
        The pool's start method (:func:`pool_context`).

    Yields
    ------
    concurrent.futures.Executor
        The pool started here is shut down when the block ends, with what is still queued cancelled: after
        its workers end when the block ends normally; without waiting for the tasks already running when the
        block raises (an error, a Ctrl-C) or the pool is broken (a worker died).

    Examples
    --------
    >>> with use_pool(2) as ex:
    ...     sorted(ex.map(abs, [-2, 1]))
    [1, 2]
    """
    if executor is not None:
        yield executor
        return
    pool = process_pool(jobs, fork=fork)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=not getattr(pool, "_broken", False), cancel_futures=True)


def _serve(conn, creator_pid, pdeathsig, prepare):
    """A :class:`Helper`'s process: watch the parent, run `prepare`, then answer calls until the pipe closes."""
    watch_parent(creator_pid, pdeathsig)
    signal.signal(signal.SIGINT, signal.SIG_IGN)        # a Ctrl-C is the parent's to handle (it ends us)
    if prepare is not None:
        with contextlib.suppress(Exception):           # (a call that needs what failed raises the error itself)
            prepare()
    while True:
        try:
            fn, args, kwargs = conn.recv()
        except (EOFError, OSError):                     # the parent closed the pipe (or is gone)
            return
        try:
            out = (True, fn(*args, **kwargs))
        except Exception as e:                          # noqa: BLE001 - raised again in the parent
            out = (False, e)
        conn.send(out)


class Helper:
    """One forked helper process that runs `prepare` at once and then calls sent to it, one at a time.

    Unlike a pool it starts no thread in this process (a later fork, a pool's, stays single-threaded), and it
    is a daemon: it ends with this process, or with :meth:`close`, even in the middle of its preparation.

    Parameters
    ----------
    prepare : callable, optional
        Run first in the helper (imports, caches), while this process goes on.

    Raises
    ------
    RuntimeError
        No fork start method on this platform (:func:`pool_context`).
    """

    def __init__(self, prepare=None):
        ctx = pool_context(True)
        if ctx is None:
            raise RuntimeError("a Helper needs the fork start method")
        self._conn, child = ctx.Pipe()
        in_main = threading.current_thread() is threading.main_thread()
        self._proc = ctx.Process(target=_serve, args=(child, os.getpid(), in_main, prepare), daemon=True,
                                 name="ldvkit-helper")
        self._proc.start()
        child.close()

    def call(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` in the helper (its exception raised here).

        Raises
        ------
        ChildProcessError
            The helper has died (killed, crashed) or was closed: the caller can do the work itself.
        """
        try:
            self._conn.send((fn, args, kwargs))
            ok, value = self._conn.recv()
        except (EOFError, OSError) as e:                 # BrokenPipeError, ConnectionResetError included
            raise ChildProcessError(f"helper process {self._proc.pid} is gone") from e
        if not ok:
            raise value
        return value

    def close(self):
        """End the helper (at once when it is still preparing) and wait for it."""
        with contextlib.suppress(OSError):
            self._conn.close()
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _set_pdeathsig() -> bool:
    """Ask the Linux kernel to SIGKILL this process when its parent thread ends; False where not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def watch_parent(creator_pid: int, pdeathsig: bool = True) -> None:
    """Pool-worker initializer: end this worker when its parent process dies.

    Parameters
    ----------
    creator_pid : int
        The process that created the pool.
    pdeathsig : bool
        Whether the pool was created in its process's main thread: then Linux's parent-death signal is set too,
        unless the fork that started this worker says it came from another thread.
    """
    parent = os.getppid()
    if _FORKED_BY is not None and _FORKED_BY[0] == parent:
        pdeathsig = _FORKED_BY[1]                  # forked: the thread that forked is known
    if pdeathsig:
        _set_pdeathsig()
    # the parent may have died between the fork and here (the death signal was not yet armed)
    if not _alive(creator_pid) or os.getppid() != parent:
        os._exit(1)

    def watch():
        while True:
            time.sleep(POLL_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="ldvkit-parent-watch", daemon=True).start()
