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
"""
from __future__ import annotations

import os
import sys

__all__ = ["process_pool", "pool_context", "watch_parent", "POLL_S"]

#: Seconds between two checks of the parent by a worker's watchdog thread.
POLL_S = 0.5

_PR_SET_PDEATHSIG = 1

#: (pid, forked from the main thread) of the last fork this process made: the child reads its parent's value.
_FORKED_BY: tuple[int, bool] | None = None


def _note_fork():
    import threading
    global _FORKED_BY
    _FORKED_BY = (os.getpid(), threading.current_thread() is threading.main_thread())


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_note_fork)


def pool_context(fork: bool = True):
    """The multiprocessing context of the pools: fork where the platform has it (workers inherit the parent's
    imports, numba cache and matplotlib: they start in milliseconds) when `fork`, else the platform default."""
    import multiprocessing as mp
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
    import threading
    from concurrent.futures import ProcessPoolExecutor
    in_main = threading.current_thread() is threading.main_thread()
    return ProcessPoolExecutor(max_workers=max_workers, mp_context=pool_context(fork), initializer=watch_parent,
                               initargs=(os.getpid(), in_main))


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
        import ctypes
        import signal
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
    import threading
    import time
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
