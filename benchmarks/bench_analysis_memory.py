"""Peak and retained memory of the report's analysis stage (issue 9, "Scale").

For a stitched map, runs :func:`ldvkit.report.quantities.compute_quantities` as the report does, then each
analysis function it calls (with the arguments it uses) on its own, and prints per row: resident memory
before, the peak during the call, after it (its outputs still held), after ``malloc_trim(0)`` (what glibc
gives back: the difference between "after" and "trimmed" is freed heap the allocator had kept, not live
data), the peak above the input in GB and in units of the map's size, the memory retained, and the wall time.

Peaks are Linux's ``VmHWM``, reset before each call by writing 5 to ``/proc/self/clear_refs``; RSS is
``VmRSS`` (``/proc/self/status``). Target: peak above the input at most ~0.5 map, retained only the small
outputs.

    python benchmarks/bench_analysis_memory.py                       # a simulated 300-bead R2 map (5 MHz, 8 ms)
    python benchmarks/bench_analysis_memory.py --map OUT/stitched.h5 [--sim]
    python benchmarks/bench_analysis_memory.py --core-bench          # /tmp/core_bench/{S,M,XL}_out/stitched.h5

``--sim`` also analyses the report's simulated side of that map: the map's chain simulated at its nominal
striker velocity, interpolated onto the map's time grid (:func:`~ldvkit.report.quantities.sim_on_grid`),
analysed on the measured map's particle ranges.
"""
from __future__ import annotations

import argparse
import ctypes
import gc
import math
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import _procmem as _pm  # noqa: E402
import sim  # noqa: E402
from ldvkit import SurfaceMap, analysis  # noqa: E402
from ldvkit.analysis import _tracking  # noqa: E402
from ldvkit.report import quantities as Q  # noqa: E402

try:
    _libc = ctypes.CDLL("libc.so.6")
except OSError:                                      # not glibc: no trim column
    _libc = None


def rss():
    """RSS now, GB."""
    return _pm.rss() / 1e9


def trim():
    gc.collect()
    if _libc is not None:
        _libc.malloc_trim(0)
    return rss()


def measure(label, fn, map_gb):
    """Run fn(); print before / peak / after / trimmed RSS; return fn's result."""
    gc.collect()
    before = trim()
    _pm.reset_peak()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = fn()
    wall = time.perf_counter() - t0
    peak = _pm.peak() / 1e9
    after = rss()
    trimmed = trim()
    above = peak - before
    print(f"  {label:34s} {before:6.2f} {peak:6.2f} {after:6.2f} {trimmed:7.2f}   {above:6.2f} {above / map_gb:6.2f}"
          f"   {after - before:+6.2f} {trimmed - before:+7.2f}   {wall:6.1f}", flush=True)
    return out


def header(title, m):
    gb = m.v.size * 8 / 1e9
    print(f"\n{title}: v {m.v.shape} {m.v.dtype}; map (float64) {gb:.3f} GB")
    print(f"  {'stage':34s} {'before':>6s} {'peak':>6s} {'after':>6s} {'trimmed':>7s}   {'+peak':>6s} {'maps':>6s}"
          f"   {'kept':>6s} {'kept*':>7s}   {'time s':>6s}")
    print(f"  {'':34s} {'GB':>6s} {'GB':>6s} {'GB':>6s} {'GB':>7s}   {'GB':>6s} {'':>6s}   {'GB':>6s} {'GB':>7s}")
    return gb


def _nbytes(o):
    if isinstance(o, np.ndarray):
        return o.nbytes
    if isinstance(o, dict):
        return sum(_nbytes(v) for v in o.values())
    if isinstance(o, (list, tuple)):
        return sum(_nbytes(v) for v in o)
    return 0


def analyse(title, m, *, what="measured", runs=None):
    gb = header(title, m)
    res = {}

    def run_cq():
        res["q"] = Q.compute_quantities(m, what=what, runs=runs)
        res["peak"] = _pm.peak() / 1e9
        return res["q"]
    before = trim()
    q = measure("compute_quantities", run_cq, gb)
    out_gb = _nbytes([q.energy, q.frequency, q.wavenumber, q.pulse_speed_profile]) / 1e9
    print(f"  {'':34s} outputs held {out_gb:.3f} GB ({out_gb / gb:.2f} maps); peak above input and outputs "
          f"{res['peak'] - before - out_gb:.3f} GB ({(res['peak'] - before - out_gb) / gb:.2f} maps)")
    runs = q.runs
    del q, res
    full = (int(m.particles[0]), int(m.particles[-1]))

    def sel(key):
        run = runs.get(key)
        if run is None:
            return None, None
        return run, (m if run == full else m.select(particles=run))

    for key in ("energy", "spectra", "speed", "waves"):
        run = runs.get(key)
        if run is not None and run != full:
            measure(f"select(particles={run})", lambda: m.select(particles=run), gb)
    measure("noise_sigma", lambda: _tracking.noise_sigma(m), gb)
    sig = _tracking.noise_sigma(m)
    floor = 5.0 * sig if np.any(sig > 0) else None
    measure("leading_peak (whole map)", lambda: _tracking.leading_peak(m.v, floor=floor), gb)
    run, s = sel("energy")
    if s is not None:
        n = analysis.pulse_energy_particles(m)
        measure("leading_pulse_energy", lambda: analysis.leading_pulse_energy(s, n_particles=n), gb)
    measure("frequency_map", lambda: analysis.frequency_map(m), gb)
    run, s = sel("spectra")
    if s is not None:
        homogeneous = bool(np.all(m.heavy) or not np.any(m.heavy))
        for mode in ("mixed",) if homogeneous else ("mixed", "heavy", "light"):
            measure(f"wavenumber_map({mode})",
                    lambda: analysis.wavenumber_map(s, mode=mode, nfft=Q._wavenumber_nfft(run, mode),
                                                    frame_step=Q._frame_step(s)), gb)
    run, s = sel("speed")
    if s is not None:
        measure("pulse_speed", lambda: analysis.pulse_speed(s), gb)
    run, s = sel("waves")
    if s is not None:
        measure("solitary_wave_width", lambda: analysis.solitary_wave_width(s), gb)
    return runs


def sim_side(m):
    """The report's simulated map for measured map ``m`` (its chain at the nominal striker velocity)."""
    ch = m.chain
    r_s = (3.0 * m.striker_mass_kg / (4.0 * math.pi * ch.material.rho)) ** (1.0 / 3.0)
    t_end = float(m.t[-1] - m.t[0])
    full = Q.simulate_chain(ch, r_s, m.v0_nominal, t_end, m.sample_rate)
    return Q.sim_on_grid(full, m.t).select(particles=(int(m.particles[0]), int(m.particles[-1])))


def warm_up():
    """compute_quantities once on a small map: the first call loads modules (scipy.stats, pyFFTW, ...) and
    fills caches; that memory is the process's, not the stage's, so the rows below start after it."""
    res = sim.simulate(sim.paper_chain("R2", n_beads=40), t_end=1e-3, sample_rate=1e6)
    small = SurfaceMap.from_result(res)
    gb = header("warm-up (first call: imports and caches)", small)
    measure("compute_quantities", lambda: Q.compute_quantities(small, what="simulation"), gb)


def default_map():
    """A 300-bead R2 chain struck at 0.94 m/s, 8 ms sampled at 5 MHz: the size of the XL report's map."""
    chain = sim.paper_chain("R2", n_beads=300)
    res = sim.simulate(chain, t_end=8e-3, striker=sim.Striker(velocity=0.94, radius=19.05e-3 / 2), sample_rate=5e6)
    return SurfaceMap.from_result(res)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", action="append", type=Path, help="stitched.h5 (repeatable)")
    ap.add_argument("--core-bench", action="store_true", help="the S/M/XL maps under /tmp/core_bench found")
    ap.add_argument("--sim", action="store_true", help="also the report's simulated side of each map")
    a = ap.parse_args(argv)
    from ldvkit.io.hdf5 import load_map
    paths = list(a.map or [])
    if a.core_bench:
        paths += [p for p in (Path(f"/tmp/core_bench/{s}_out/stitched.h5") for s in ("S", "M", "XL")) if p.exists()]
    print(f"start RSS {rss():.2f} GB; columns: RSS before / peak / after (outputs held) / after malloc_trim; "
          f"peak above the input (GB, maps); kept = after - before (kept* trimmed); wall time")
    warm_up()
    if not paths:
        analyse("simulated R2, 300 beads, 5 MHz, 8 ms", default_map(), what="simulation")
        return
    for p in paths:
        m = load_map(p)
        runs = analyse(str(p), m)
        if a.sim:
            s = sim_side(m)
            del m
            gc.collect()
            analyse(f"{p} (simulated side)", s, what="simulation", runs=runs)
            del s
        else:
            del m
        gc.collect()


if __name__ == "__main__":
    main()
