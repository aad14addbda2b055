"""Benchmark: memory and time of the report's figure stage, per figure task, and of ``save_map``.

    python benchmarks/bench_figures_memory.py [--map stitched.h5] [--no-sim] [--skip-save] [--dpi DPI]

The map is ``--map`` (a report's ``stitched.h5``; its sibling ``summary.json``, when present, gives
the shot entries of the inventory/alignment figures) or, without it, one synthesized here: a
300-bead R1 chain simulated at 5 MHz for 8 ms, three repetitions (the simulated trace with 1 %
noise, two traces missing): 300 x 3 x 40,000 samples, 0.29 GB, about the XL bench folder.
The simulation side of the report is stood in for by the map's first repetition (same grid, one
repetition, as ``sim_on_grid`` gives), analysed on the measured map's particle ranges, so the
figures have the same panels and array sizes as in ``ldvkit report`` (``--no-sim``: without it).

Printed:

* building the tasks (``early_tasks`` + ``late_tasks``): time, peak RSS above its input;
* ``render_all(tasks)`` as the report calls it (jobs=1): time, peak RSS above its input, and the RSS
  it leaves behind (what the figures retain), in GB and in units of the map's float64 size;
* the same per figure task (``render_all([task])``, one at a time);

each of these in a process forked after the analysis, so each starts from the same state;
* ``save_map``: this tree's time and file size, and the ``v`` dataset written with h5py under the
  old settings (gzip level 4, h5py's automatic chunks) and a few alternatives, side by side.

Peak RSS is the kernel's high-water mark (``VmHWM``, reset through ``/proc/self/clear_refs``);
Linux only.  Run it with ``PYTHONPATH`` at the tree to measure (``PYTHONPATH=/path/to/tree``), so
two checkouts can be compared on the same map.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import _procmem as _pm


def measure(fn):
    """``(result, seconds, peak above the RSS before, RSS after minus before)``, bytes."""
    gc.collect()
    before = _pm.rss()
    _pm.reset_peak()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    peak_above = _pm.peak() - before
    return out, dt, peak_above, _pm.rss() - before


def measure_forked(fn):
    """:func:`measure` of ``fn`` in a forked child (the result is not returned): every measurement starts
    from the same process state, not reusing heap that an earlier measurement freed but kept."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                                  # child
        os.close(r)
        try:
            _, dt, peak, held = measure(fn)
            os.write(w, json.dumps([dt, peak, held]).encode())
        finally:
            os._exit(0)
    os.close(w)
    with os.fdopen(r) as f:
        data = f.read()
    os.waitpid(pid, 0)
    return (None, *json.loads(data))


def synth_map(n_beads=300, fs=5e6, t_end=8e-3, n_rep=3, seed=1):
    import sim
    from ldvkit import SurfaceMap
    res = sim.simulate(sim.paper_chain("R1", n_beads=n_beads), t_end=t_end, sample_rate=fs)
    m = SurfaceMap.from_result(res)
    rng = np.random.default_rng(seed)
    one = m.v[0]
    scale = 0.01 * float(np.nanmax(np.abs(one)))
    v = np.empty((n_rep,) + one.shape)
    for r in range(n_rep):
        v[r] = one * (1 + 0.01 * rng.standard_normal()) + scale * rng.standard_normal(one.shape)
    v[1, 7] = np.nan
    v[2, n_beads // 2] = np.nan
    sv = np.full((n_rep, m.n_p), m.v0_nominal)
    return SurfaceMap(m.t, m.particles, v, m.positions_m, m.masses_kg, m.heavy, sv, m.v0_nominal,
                      m.striker_mass_kg, m.bead_beta, "rescaled", np.arange(1, n_rep + 1), m.chain,
                      {"source": "bench_figures_memory synthetic"})


def entries_of(smap, summary=None):
    """Shot entries for the inventory/alignment figures: a report's ``summary.json`` ``shots``, else one
    ok entry per trace of the map (rejected where missing)."""
    if summary is not None and summary.exists():
        shots = json.loads(summary.read_text()).get("shots")
        if shots:
            return shots
    out = []
    miss = smap.missing
    for r, rep in enumerate(smap.repetitions):
        for i, p in enumerate(smap.particles):
            out.append({"file": f"p{p}_r{rep}", "particle": int(p), "repetition": int(rep),
                        "status": "rejected" if miss[r, i] else "ok", "reason": "missing" if miss[r, i] else "",
                        "impact_time_s": 1e-4, "striker_velocity_m_s": float(smap.striker_velocity_m_s[r, i])})
    return out


def save_variants(smap, folder):
    """Time and size of ``v`` written with h5py under several dataset settings (old first)."""
    import h5py
    v = smap.v
    n_rep, n_p, n_t = v.shape
    rows = max(1, min(n_p, (1 << 20) // (8 * n_t)))        # about 1 MiB chunks of whole time rows
    variants = [
        ("old: gzip 4, auto chunks", dict(compression="gzip")),
        ("none, contiguous", dict()),
        ("gzip 1 + shuffle, auto chunks", dict(compression="gzip", compression_opts=1, shuffle=True)),
        (f"gzip 1 + shuffle, chunks (1, {rows}, n_t)", dict(compression="gzip", compression_opts=1, shuffle=True,
                                                            chunks=(1, rows, n_t))),
        (f"lzf + shuffle, chunks (1, {rows}, n_t)", dict(compression="lzf", shuffle=True, chunks=(1, rows, n_t))),
    ]
    out = []
    for label, kw in variants:
        path = Path(folder) / "variant.h5"
        t0 = time.perf_counter()
        with h5py.File(path, "w") as f:
            f.create_dataset("v", data=v, **kw)
        w = time.perf_counter() - t0
        t0 = time.perf_counter()
        with h5py.File(path, "r") as f:
            back = f["v"][()]
        r = time.perf_counter() - t0
        assert np.array_equal(back, v, equal_nan=True)
        out.append((label, w, r, path.stat().st_size))
        del back
        path.unlink()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", type=Path, help="a stitched.h5 (default: synthesize a 300-bead, 5 MHz, 8 ms map)")
    ap.add_argument("--no-sim", action="store_true", help="no simulation panels")
    ap.add_argument("--skip-save", action="store_true", help="do not time save_map")
    ap.add_argument("--dpi", type=float, default=None)
    ap.add_argument("--keep-pngs", type=Path, help="write the PNGs to this folder")
    args = ap.parse_args(argv)

    import ldvkit
    from ldvkit.io import hdf5
    from ldvkit.report import figures, tasks as T
    from ldvkit.report.quantities import compute_quantities

    t0 = time.perf_counter()
    if args.map is not None:
        smap = hdf5.load_map(args.map)
        src = str(args.map)
    else:
        smap = synth_map()
        src = "synthetic 300-bead R1 chain, 5 MHz, 8 ms, 3 repetitions"
    G = 1e9
    mapb = smap.v.size * 8
    print(f"ldvkit {ldvkit.__version__} from {Path(ldvkit.__file__).parent}")
    print(f"map: {src}: v {smap.v.shape}, {mapb / G:.3f} GB float64 ({time.perf_counter() - t0:.1f} s to get)")
    t0 = time.perf_counter()
    meas = compute_quantities(smap, what="measured")
    sim_map = sim_q = None
    if not args.no_sim:
        sim_map = smap.select(repetitions=[int(smap.repetitions[0])])
        sim_q = compute_quantities(sim_map, what="simulation", runs=meas.runs)
    print(f"analysis (not measured): {time.perf_counter() - t0:.1f} s")
    entries = entries_of(smap, None if args.map is None else args.map.parent / "summary.json")
    dpi = {} if args.dpi is None else {"dpi": args.dpi}
    figures.warm_up()

    def row(label, dt, peak, held):
        print(f"{label:24s} {dt:7.2f} {peak / G:8.3f} {peak / mapb:7.2f} {held / G:8.3f} {held / mapb:7.2f}")

    head = f"{'stage / task':24s} {'time s':>7s} {'peak GB':>8s} {'/ map':>7s} {'left GB':>8s} {'/ map':>7s}"
    print("\npeak: RSS high-water mark above the RSS before; left: RSS after minus before")
    print(head)
    tasks, dt, peak, held = measure(lambda: T.early_tasks(entries, smap) + T.late_tasks(smap, meas, sim_map, sim_q))
    row("build tasks", dt, peak, held)

    def render(ts):
        pngs = figures.render_all(ts, jobs=1, **dpi)
        if args.keep_pngs is not None:
            args.keep_pngs.mkdir(parents=True, exist_ok=True)
            for name, png in pngs.items():
                (args.keep_pngs / f"{name}.png").write_bytes(png)

    row("render_all (all tasks)", *measure_forked(lambda: render(tasks))[1:])
    for task in tasks:
        row(f"  {task.name}", *measure_forked(lambda: render([task]))[1:])

    if not args.skip_save:
        with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
            print("\nsave_map (this tree), then the v dataset alone under several h5py settings")
            path = Path(tmp) / "stitched.h5"
            t0 = time.perf_counter()
            hdf5.save_map(smap, path)
            w = time.perf_counter() - t0
            t0 = time.perf_counter()
            back = hdf5.load_map(path)
            r = time.perf_counter() - t0
            same = np.array_equal(back.v, smap.v, equal_nan=True)
            del back
            print(f"{'setting':44s} {'write s':>8s} {'read s':>7s} {'MB':>8s} {'/ map':>6s}")
            print(f"{'save_map / load_map (whole file)':44s} {w:8.2f} {r:7.2f} {path.stat().st_size / 1e6:8.1f} "
                  f"{path.stat().st_size / mapb:6.3f}  round trip exact: {same}")
            for label, w, r, size in save_variants(smap, tmp):
                print(f"{label:44s} {w:8.2f} {r:7.2f} {size / 1e6:8.1f} {size / mapb:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
