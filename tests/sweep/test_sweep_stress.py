"""Workers stopped at random moments during sweeps (issue 21, item 4): on a Dask scheduler with two workers
started as separate processes, and on the local process pool of ``ldvkit sweep --jobs 2``. Ten stops each
(SIGTERM and SIGKILL in turn) over several sweeps; every point must come back ok, with the serial run's
values, or failed with a message saying that a worker died. Bounded: small chains, a fixed number of stops.
"""
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from ldvkit import sweep
from ldvkit.sweep.outputs import read_csv

pytestmark = pytest.mark.slow
psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
GRID = {"mass_ratio": list(np.round(np.linspace(0.3, 1.0, 24), 6))}
OPTS = dict(n_beads=90, energy_at=[10, 80])
STOPS = 10
#: At most this many sweeps, and this many seconds of them, to place the stops (a quiet machine runs a sweep
#: faster than a loaded one: the stops come at random moments inside whatever time a sweep takes)
MAX_SWEEPS, MAX_SECONDS = 40, 120.0
SIGNALS = (signal.SIGTERM, signal.SIGKILL)
DIED = "worker process died"


@pytest.fixture(scope="module")
def reference():
    return sweep.run(GRID, jobs=1, **OPTS)


def _check(df, ref, what):
    assert len(df) == len(ref), what
    for _, row in df[df["status"] != "ok"].iterrows():
        assert row["status"] == "failed" and DIED in row["error"], (what, row["error"])
    ok = df["status"] == "ok"
    cols = [c for c in ref.columns if c not in ("status", "error", "wall_s")]
    got = df.loc[ok, cols].to_numpy(dtype=float)
    want = ref.set_index("mass_ratio").loc[df.loc[ok, "mass_ratio"]].reset_index()[cols].to_numpy(dtype=float)
    np.testing.assert_array_equal(got, want, err_msg=what)
    print(f"{what}: {int(ok.sum())} ok, {int((~ok).sum())} failed (a worker died)")     # shown with -s
    return int((~ok).sum())


# ----------------------------------------------------------------------------------------------- Dask
def _start_worker(scheduler_file):
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                             str(scheduler_file), "--nthreads", "1", "--no-nanny", "--no-dashboard",
                             "--host", "127.0.0.1"], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_dask_workers_stopped_at_random_moments(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    rng = random.Random(21)
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--scheduler-file",
                               str(sched_file), "--port", "0", "--host", "127.0.0.1", "--no-dashboard"],
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    workers = []
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        workers += [_start_worker(sched_file), _start_worker(sched_file)]
        stops, sweeps, n_failed = 0, 0, 0
        with distributed.Client(scheduler_file=str(sched_file), timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            t_end = time.monotonic() + MAX_SECONDS
            while stops < STOPS and sweeps < MAX_SWEEPS and time.monotonic() < t_end:
                done = threading.Event()
                kills = []

                def killer():
                    nonlocal stops
                    while not done.is_set() and stops < STOPS and len(kills) < 4:   # several sweeps
                        if done.wait(rng.uniform(0.05, 0.6)):
                            return
                        alive = [w for w in workers if w.poll() is None]
                        if not alive:
                            continue
                        victim = rng.choice(alive)
                        sig = SIGNALS[stops % 2]
                        victim.send_signal(sig)
                        kills.append(sig)
                        stops += 1
                        workers.append(_start_worker(sched_file))      # a replacement joins the scheduler

                t = threading.Thread(target=killer, daemon=True)
                t.start()
                try:
                    df = sweep.run(GRID, executor=client.get_executor(pure=False), **OPTS)
                finally:
                    done.set()
                    t.join()
                sweeps += 1
                n_failed += _check(df, reference, f"dask sweep {sweeps} ({len(kills)} stops: {kills})")
        assert stops == STOPS
    finally:
        for p in workers + procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


# ----------------------------------------------------------------------------------------------- pool
def _pool_workers(pid):
    try:
        kids = psutil.Process(pid).children()
    except psutil.NoSuchProcess:
        return []
    out = []
    for k in kids:
        try:
            if "resource_tracker" not in " ".join(k.cmdline()):
                out.append(k)
        except psutil.Error:
            pass
    return out


def test_pool_workers_stopped_at_random_moments(tmp_path, reference):
    rng = random.Random(4)
    values = ",".join(repr(float(x)) for x in GRID["mass_ratio"])
    stops, sweeps = 0, 0
    t_end = time.monotonic() + MAX_SECONDS
    while stops < STOPS and sweeps < MAX_SWEEPS and time.monotonic() < t_end:
        out = tmp_path / f"sw{sweeps}"
        proc = subprocess.Popen([sys.executable, "-m", "ldvkit", "sweep", f"mass_ratio={values}", "--beads",
                                 str(OPTS["n_beads"]), "--energy-at", "10,80", "--jobs", "2", "-q", "-o", str(out)],
                                env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        kills = []
        while proc.poll() is None and stops < STOPS and len(kills) < 4:
            time.sleep(rng.uniform(0.2, 0.8))
            kids = _pool_workers(proc.pid)
            if not kids:
                continue
            sig = SIGNALS[stops % 2]
            try:
                rng.choice(kids).send_signal(sig)
            except psutil.NoSuchProcess:
                continue
            kills.append(sig)
            stops += 1
        _, err = proc.communicate(timeout=180)
        assert proc.returncode in (0, 1), err
        sweeps += 1
        _check(read_csv(out / "sweep.csv"), reference, f"pool sweep {sweeps} ({len(kills)} stops: {kills}): {err}")
    assert stops == STOPS
