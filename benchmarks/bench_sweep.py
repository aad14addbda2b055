"""Benchmark of ldvkit.sweep on its executors (prints what benchmarks/README.md records).

Run:  python benchmarks/bench_sweep.py [--repeat 3] [--jobs 2] [--quick]

1. 16 points (mass_ratio 0.2..1) of a 164-bead, 4 ms chain: serial (``jobs=1``), the process pool on
   ``--jobs`` workers, ``--jobs`` plain forked processes each looping over its share (no executor: the
   machine's ceiling for that many workers) and a Dask ``LocalCluster`` of ``--jobs`` worker processes,
   interleaved, best of ``--repeat`` each. The pool is started by every ``sweep.run`` (as a user gets it); the cluster is
   started once before timing (its start-up is printed apart). Targets: pool >= 1.8x serial on 2 cores,
   Dask within 15 % of the pool.
2. Overhead per point: 400 trivial points (10 beads, 0.1 ms) on the pool: wall time per point, the
   worker's own compute per point, with and without OUT (the checkpointed files). Target < 20 ms.
3. A v0 axis of 20 values (R1, 300 beads, default t_end) against one v0 and against 20 separate
   simulations. Target: about one simulation.
4. Memory: the bytes a worker sends back for one 300-bead point (pickled), metrics only vs with the
   whole result (``store_maps=True``).
"""

import argparse
import os
import pickle
import resource
import tempfile
import time

import numpy as np

from ldvkit import sweep
from ldvkit.sweep import metrics as M
from ldvkit.sweep.tasks import make_tasks, run_task, warm_worker
from _machine import machine         # benchmarks/_machine.py (the script's folder is on sys.path)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def cpu_s():
    """CPU seconds (user + system) of this process and of its finished children (the pool's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _share(tasks, mspec):
    for points, ref_v0 in tasks:
        run_task(points, mspec, ref_v0)


def plain_processes(grid, opts, jobs):
    """What the machine gives: `jobs` forked processes, each computing its share of the tasks in a loop, no
    executor (no task queue, no results sent back), timed from the first fork to the last join."""
    import multiprocessing as mp
    pts = sweep.resolve_points(grid, **opts)
    tasks = make_tasks(pts, {p.index for p in pts})
    mspec = M.resolve_metrics(None)
    ctx = mp.get_context("fork")
    t = time.perf_counter()
    procs = [ctx.Process(target=_share, args=(tasks[i::jobs], mspec)) for i in range(jobs)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="skip the Dask cluster")
    a = ap.parse_args()
    print("machine:", machine())
    t, _ = timed(warm_worker)
    print(f"warm_worker() (sim.warmup + analysis imports): {t:.2f} s")

    # ---------------------------------------------------------------- 1. serial vs pool vs Dask
    grid = {"mass_ratio": list(np.linspace(0.2, 1.0, 16))}
    opts = dict(case="R1", n_beads=164, t_end=4e-3, energy_at=[40, 80])
    print(f"\n== 16 points, 164 beads, 4 ms (R1 diameters, mass_ratio 0.2..1), best of {a.repeat} ==")
    runners = {"serial (jobs 1)": lambda: sweep.run(grid, jobs=1, **opts),
               f"pool (jobs {a.jobs})": lambda: sweep.run(grid, jobs=a.jobs, **opts),
               f"{a.jobs} plain processes": lambda: plain_processes(grid, opts, a.jobs)}
    cluster = None
    if not a.quick:
        import contextlib
        stack = contextlib.ExitStack()
        t, ex = timed(lambda: stack.enter_context(sweep.dask_executor("local", n_workers=a.jobs)))
        print(f"Dask LocalCluster({a.jobs} worker processes) start + warm-up: {t:.2f} s (not in the times below)")
        runners[f"dask LocalCluster ({a.jobs})"] = lambda: sweep.run(grid, executor=ex, **opts)
        cluster = stack
    times = {k: [] for k in runners}
    cpus = {k: [] for k in runners}
    frames = {}
    for _ in range(a.repeat):
        for k, fn in runners.items():
            c = cpu_s()
            t, df = timed(fn)
            times[k].append(t)
            cpus[k].append(cpu_s() - c)
            frames[k] = df
    ref = frames["serial (jobs 1)"]
    compute = float(ref["wall_s"].sum())
    plain = f"{a.jobs} plain processes"
    for k in runners:
        if k == plain:
            print(f"{k:28s} {min(times[k]):7.2f} s  (median {np.median(times[k]):.2f} s)  no executor: each "
                  f"process loops over its share, the machine's ceiling for {a.jobs} workers")
            continue
        same = all(np.allclose(frames[k][c], ref[c], rtol=1e-12, equal_nan=True)
                   for c in ("E_lead_p40", "E_lead_p80", "speed_m_s", "width_particles"))
        print(f"{k:28s} {min(times[k]):7.2f} s  (median {np.median(times[k]):.2f} s)  "
              f"metrics identical to serial: {same}")
    b = {k: min(v) for k, v in times.items()}
    ks = [k for k in b if k != plain]
    print(f"worker compute (sum of wall_s, serial): {compute:.2f} s = {compute / 16 * 1e3:.0f} ms per point")
    # the machine's speed drifts by tens of percent over seconds (other tenants): the ratio within each
    # round (serial and pool run back to back) is steadier than the ratio of the best times
    rounds = [s_ / p_ for s_, p_ in zip(times[ks[0]], times[ks[1]])]
    print(f"pool / serial within each round: {', '.join(f'{r:.2f}' for r in rounds)}x; median {np.median(rounds):.2f}x")
    print(f"speed-up pool / serial: {b[ks[0]] / b[ks[1]]:.2f}x (target >= 1.8x); "
          f"{a.jobs} plain processes / serial: {b[ks[0]] / b[plain]:.2f}x (the machine's ceiling); "
          f"pool time / plain processes: {b[ks[1]] / b[plain]:.2f}")
    if len(ks) > 2:
        print(f"Dask / pool time: {b[ks[2]] / b[ks[1]]:.2f} (target <= 1.15)")
    # on a shared machine the wall-clock speed-up is what the other users leave; the CPU time says what the
    # pool costs: equal CPU time means no overhead, and wall = CPU / workers once each worker has a core
    c_ser, c_pool = float(np.median(cpus[ks[0]])), float(np.median(cpus[ks[1]]))
    c_plain = float(np.median(cpus[plain]))
    print(f"CPU time of the {a.jobs} plain processes: {c_plain:.2f} s ({c_plain / c_ser:.2f}x serial: what running "
          f"{a.jobs} processes at once costs on this machine, executor or not)")
    print(f"CPU time (median, this process + pool workers): serial {c_ser:.2f} s, pool {c_pool:.2f} s "
          f"({c_pool / c_ser:.2f}x); with a core per worker the pool would take ~{c_pool / a.jobs:.2f} s: "
          f"{c_ser / (c_pool / a.jobs):.2f}x serial")
    if cluster is not None:
        cluster.close()

    # ---------------------------------------------------------------- 2. overhead per point
    n = 400
    tgrid = {"mass_ratio": list(np.linspace(0.2, 1.0, n))}
    topts = dict(n_beads=10, t_end=1e-4, energy_at=[5])
    print(f"\n== overhead: {n} trivial points (10 beads, 0.1 ms, every metric), best of {a.repeat} ==")
    res = {"serial": [], "pool": [], "pool + OUT": []}
    comp = None
    for _ in range(a.repeat):
        t, df = timed(lambda: sweep.run(tgrid, jobs=1, **topts))
        res["serial"].append(t)
        comp = float(df["wall_s"].mean())
        t, _ = timed(lambda: sweep.run(tgrid, jobs=a.jobs, **topts))
        res["pool"].append(t)
        with tempfile.TemporaryDirectory() as d:
            t, _ = timed(lambda: sweep.run(tgrid, jobs=a.jobs, out=os.path.join(d, "o"), **topts))
        res["pool + OUT"].append(t)
    for k, v in res.items():
        print(f"{k:12s} {min(v):6.2f} s  -> {min(v) / n * 1e3:6.2f} ms per point (wall, pool start included)")
    print(f"compute in the worker (simulation + metrics): {comp * 1e3:.2f} ms per point")
    per = min(res["pool"]) / n
    print(f"pool: {per * 1e3:.2f} ms wall per point (target < 20 ms); beyond the compute, per worker slot: "
          f"{(per * a.jobs - comp) * 1e3:.2f} ms")

    # ---------------------------------------------------------------- 3. a v0 axis
    v0s = list(np.linspace(0.5, 2.0, 20))
    print("\n== v0 axis of 20 values, R1, 300 beads, default t_end (serial) ==")
    t1, _ = timed(lambda: sweep.run({"v0": [0.94]}, jobs=1))
    t20, df20 = timed(lambda: sweep.run({"v0": v0s}, jobs=1))
    t_sep = 0.0
    for v in v0s[:5]:                         # 5 of the 20 separate simulations, scaled x4
        t_sep += timed(lambda: sweep.run({"v0": [v]}, jobs=1))[0]
    t_sep *= 4
    print(f"one v0              : {t1:6.2f} s")
    print(f"v0 axis of 20 values: {t20:6.2f} s  ({t20 / t1:.2f}x one v0)")
    print(f"20 separate runs    : {t_sep:6.2f} s  ({t_sep / t1:.1f}x; 5 timed, x4)")
    print(f"all ok: {set(df20['status']) == {'ok'}}; E_lead_p80 spread over v0: "
          f"{np.ptp(df20['E_lead_p80']):.2e} (the Hertz scaling leaves E/E0 unchanged)")

    # ---------------------------------------------------------------- 4. memory
    p = sweep.resolve_points({"v0": [0.94]})[0]
    spec = M.resolve_metrics(None)
    small = len(pickle.dumps(run_task([p], spec, p.v0)))
    big = len(pickle.dumps(run_task([p], spec, p.v0, store_maps=True)))
    te = M.default_t_end(p)
    print(f"\n== what a worker returns, R1, 300 beads, t_end {te * 1e3:.2f} ms at 250 kHz ==")
    print(f"metrics and peak-force train: {small / 1e3:8.1f} kB;  with the whole result (--store-maps): "
          f"{big / 1e6:6.1f} MB ({big / small:.0f}x)")
    print("machine at end:", machine())


if __name__ == "__main__":
    main()
