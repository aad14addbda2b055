"""Pool workers end when their parent dies (issue 21, section 5): the shared pool of ``ldvkit._pool`` on its own
(with Linux's parent-death signal, and with the portable watchdog thread alone), and ``ldvkit report`` /
``ldvkit sweep`` / ``ldvkit paper`` killed with SIGKILL mid-run, their workers found through /proc.
"""
import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists() or os.name != "posix",
                                reason="finds the workers through /proc (Linux)")

#: Seconds every worker has to end after its parent was killed ("within a few seconds").
GONE_WITHIN_S = 5.0


def _stat(pid):
    """(ppid, state) of a process, None when it is gone."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    fields = raw[raw.rindex(")") + 2:].split()
    return int(fields[1]), fields[0]


def _descendants(pid):
    """Every live process below `pid`, from /proc."""
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None and st[1] != "Z":
                kids.setdefault(st[0], []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _alive(pid):
    st = _stat(pid)
    return st is not None and st[1] not in ("Z", "X")     # a zombie has ended (its new parent may not reap it)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@contextlib.contextmanager
def _child(args, **kw):
    """``args`` started as a subprocess (stdout and stderr piped, text), killed on the way out if still running."""
    proc = subprocess.Popen(args, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()


def _kill_and_check(proc, n_workers, *, wait_s=120.0):
    """Wait until `proc` has at least `n_workers` descendants, SIGKILL it, and require all of them gone."""
    t_end = time.monotonic() + wait_s
    workers = []
    while time.monotonic() < t_end and proc.poll() is None:
        workers = _descendants(proc.pid)
        if len(workers) >= n_workers:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        out = proc.stdout.read() if proc.stdout else ""
        pytest.fail(f"the parent ended (rc {proc.returncode}) before {n_workers} workers were seen: {out[-2000:]}")
    assert len(workers) >= n_workers, f"only {len(workers)} workers seen in {wait_s} s"
    time.sleep(0.3)                                    # mid-run: the workers are busy or waiting for work
    workers = sorted(set(workers) | set(_descendants(proc.pid)))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + GONE_WITHIN_S
    left = [w for w in workers if _alive(w)]
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = [w for w in left if _alive(w)]
    for w in left:                                     # leave no process behind, then fail
        try:
            os.kill(w, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f"workers {left} of the killed parent {proc.pid} still alive {GONE_WITHIN_S} s after it died"
    return workers


_PARENT = textwrap.dedent("""
    import sys, threading, time
    from ldvkit._pool import process_pool

    def make():
        pool = process_pool(2)
        futs = [pool.submit(time.sleep, 600) for _ in range(4)]
        return pool
    if sys.argv[1] == "thread":        # created in another thread: no parent-death signal, the watchdog alone
        box = []
        t = threading.Thread(target=lambda: box.append(make()))
        t.start()
        t.join()
    else:
        box = [make()]
    print("ready", flush=True)
    time.sleep(600)
""")


@pytest.mark.parametrize("where", ["main", "thread"], ids=["pdeathsig+watchdog", "watchdog-only"])
def test_pool_workers_end_when_parent_is_killed(where):
    with _child([sys.executable, "-c", _PARENT, where]) as proc:
        workers = _kill_and_check(proc, 2, wait_s=60)
        assert len(workers) == 2


def test_pool_watchdog_ends_worker_without_parent_death_signal():
    """The portable path: a worker whose parent-death signal is not set still ends once re-parented."""
    code = textwrap.dedent("""
        import os, sys, time
        from ldvkit import _pool
        _pool._set_pdeathsig = lambda: False          # as on macOS / Windows
        pool = _pool.process_pool(1)
        pool.submit(time.sleep, 0).result()
        print("ready", flush=True)
        time.sleep(600)
    """)
    with _child([sys.executable, "-c", code]) as proc:
        assert proc.stdout.readline().strip() == "ready"
        _kill_and_check(proc, 1, wait_s=30)


def test_pool_runs_tasks_and_keeps_workers_while_parent_lives():
    from ldvkit._pool import process_pool
    with process_pool(2) as pool:
        pids = set(pool.map(_pid_after, [0.3] * 4))
        assert len(pids) >= 1 and os.getpid() not in pids
        time.sleep(2 * 0.5 + 0.2)                      # two watchdog polls: the workers are still there
        assert all(_alive(p) for p in pids)
        assert pool.submit(sum, [1, 2, 3]).result() == 6


def _pid_after(s):
    time.sleep(s)
    return os.getpid()


def _cli(args, tmp_path):
    return _child([sys.executable, "-m", "ldvkit", *args], cwd=tmp_path)


def test_killed_report_leaves_no_worker(tmp_path):
    out = tmp_path / "out"
    with _cli(["report", str(ROOT / "sample_data" / "R1"), "-o", str(out), "-j", "2", "-q"], tmp_path) as proc:
        _kill_and_check(proc, 2)
    assert not out.exists()


def test_killed_sweep_leaves_no_worker(tmp_path):
    with _cli(["sweep", "mass_ratio=0.3:0.65:8", "--beads", "300", "--t-end", "0.02", "-o", str(tmp_path / "sw"),
                "-j", "2", "-q"], tmp_path) as proc:
        _kill_and_check(proc, 2)


@pytest.mark.slow
def test_killed_paper_leaves_no_worker(tmp_path):
    with _cli(["paper", "--quick", "-o", str(tmp_path / "paper"), "-j", "2", "-q"], tmp_path) as proc:
        _kill_and_check(proc, 2, wait_s=300)


# ----------------------------------------------------------------------------------------------- use_pool
def test_use_pool_lends_a_given_executor_and_shuts_down_its_own():
    from concurrent.futures import ThreadPoolExecutor

    from ldvkit._pool import use_pool
    with ThreadPoolExecutor(1) as given:
        with use_pool(2, given) as ex:
            assert ex is given
        assert given.submit(sum, [1, 2]).result() == 3          # still running: its owner shuts it down
    with use_pool(2) as ex:
        pids = set(ex.map(_pid_after, [0.0] * 4))
        assert os.getpid() not in pids
    with pytest.raises(RuntimeError, match="shutdown"):
        ex.submit(sum, [1])                                      # ours is shut down with the block


def test_use_pool_cancels_what_is_queued_when_the_block_raises():
    from ldvkit._pool import use_pool
    with pytest.raises(KeyError):
        with use_pool(1) as ex:
            futs = [ex.submit(time.sleep, 0.5) for _ in range(8)]
            raise KeyError("stop")
    deadline = time.monotonic() + 60                              # (the pool cancels them in its own thread)
    while not all(f.done() for f in futs) and time.monotonic() < deadline:
        time.sleep(0.05)
    # one task in the worker, at most two more in its call queue (max_workers + 1 deep): the rest never ran
    assert sum(f.cancelled() for f in futs) >= 5


# ----------------------------------------------------------------------------------------------- Helper
def _fails():
    raise ValueError("from the helper")


def test_helper_prepares_then_runs_calls_in_its_own_process():
    from ldvkit._pool import Helper
    with Helper(os.getpid) as h:
        pid = h.call(os.getpid)
        assert pid != os.getpid() and _alive(pid)
        assert h.call(sum, [1, 2, 3]) == 6 and h.call(int, "7", base=8) == 7
        with pytest.raises(ValueError, match="from the helper"):
            h.call(_fails)
        assert h.call(os.getpid) == pid                           # the same process after an error
    assert not _alive(pid)


def test_helper_that_died_says_so_and_close_ends_one_still_preparing():
    from ldvkit._pool import Helper
    h = Helper()
    pid = h.call(os.getpid)
    os.kill(pid, signal.SIGKILL)
    with pytest.raises(ChildProcessError):
        h.call(os.getpid)
    h.close()
    slow = Helper(lambda: time.sleep(600))                        # still preparing: ended at once, not waited for
    slow.close()
    assert not slow._proc.is_alive() and slow._proc.exitcode is not None


_HELPER_PARENT = textwrap.dedent("""
    import os, time
    from ldvkit._pool import Helper
    h = Helper(lambda: time.sleep(600))
    print("ready", flush=True)
    time.sleep(600)
""")


def test_helper_ends_when_parent_is_killed():
    with _child([sys.executable, "-c", _HELPER_PARENT]) as proc:
        assert proc.stdout.readline().strip() == "ready"
        _kill_and_check(proc, 1, wait_s=30)
