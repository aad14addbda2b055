"""Benchmark: aligning and stitching 200 shots, against naive alternatives, side by side in one run.

    python benchmarks/bench_stitch.py [--repeat 5] [--shots 200]

Times, interleaved (best of N each):

* ``stitch``            ldvkit.stitch.stitch(processed, v0_nominal=1.01 x nominal): one Kaiser-windowed-sinc
                        interpolation per trace (tabulated kernel), Hertz rescaling included (another v0
                        than the one align.process rescaled to, so every trace is interpolated here);
* ``stitch (reuse)``    ldvkit.stitch.stitch(processed): the traces align.process computed become the map
                        (no interpolation, no copy; their cost is inside ``process``);
* ``naive sinc``        the same arithmetic written directly: the windowed-sinc weights (np.sinc times the
                        Kaiser window, scipy.special.i0) computed afresh for every output sample and tap,
                        vectorised per shot (no kernel table, no FIR fast path);
* ``naive cubic``       scipy.interpolate.interp1d(kind="cubic") built per shot (less accurate, shown for
                        scale);
* ``process``           ldvkit.align.process (Hertz impact fit, conversion, alignment, cross-correlation QC),
                        the step before stitching, for reference.

It also prints the impact-moment error of the Hertz and threshold methods against the synthetic truth
(``ldvkit.synth``) at the default trigger noise and at 5x, and the RMS of (stitched - clean truth) on the
leading pulse in units of the LDV noise sigma.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import interpolate, special

from ldvkit import align, stitch, synth


def naive_sinc_stitch(P, v0_nominal, half_width=16, beta=8.6):
    """Reference implementation: direct kernel evaluation for every output sample and tap."""
    parts = sorted({s.meta.particle for s in P.shots})
    reps = sorted({s.meta.repetition for s in P.shots})
    out = np.full((len(reps), len(parts), P.t.size), np.nan)
    for src, t_imp, sh in zip(P.sources, P.impact_times_s, P.shots):
        v0 = sh.meta.striker_velocity_m_s
        s_t, s_v = (v0_nominal / v0) ** 0.2, v0_nominal / v0
        x = (t_imp + P.delay_s + P.t * s_t - src.t0) / src.sample_interval
        y = src.ldv
        i0 = np.floor(x).astype(int)
        k = i0[:, None] + np.arange(-half_width + 1, half_width + 1)[None, :]
        d = x[:, None] - k
        w = special.i0(beta * np.sqrt(np.clip(1 - (d / half_width) ** 2, 0, None))) / special.i0(beta)
        h = np.sinc(d) * w
        trace = np.sum(h * y[np.clip(k, 0, y.size - 1)], axis=1) / h.sum(axis=1)
        out[reps.index(sh.meta.repetition), parts.index(sh.meta.particle)] = s_v * trace
    return out


def naive_cubic_stitch(P, v0_nominal):
    parts = sorted({s.meta.particle for s in P.shots})
    reps = sorted({s.meta.repetition for s in P.shots})
    out = np.full((len(reps), len(parts), P.t.size), np.nan)
    for src, t_imp, sh in zip(P.sources, P.impact_times_s, P.shots):
        v0 = sh.meta.striker_velocity_m_s
        s_t, s_v = (v0_nominal / v0) ** 0.2, v0_nominal / v0
        f = interpolate.interp1d(src.time, src.ldv, kind="cubic", bounds_error=False)
        out[reps.index(sh.meta.repetition), parts.index(sh.meta.particle)] = s_v * f(t_imp + P.delay_s + P.t * s_t)
    return out


def impact_errors(run, method):
    truth = {(s["particle"], s["repetition"]): s["impact_time_s"] for s in run.truth["shots"]}
    e = [(align.find_impact(s, method=method).time_s - truth[(s.meta.particle, s.meta.repetition)]) / s.sample_interval
         for s in run.shots]
    return np.asarray(e)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--shots", type=int, default=200, help="number of shots (particles x 10 repetitions)")
    args = ap.parse_args(argv)
    n_p = max(1, args.shots // 10)
    run = synth.generate("R1", repetitions=10, particles=list(range(1, n_p + 1)), seed=2024,
                         n_beads=max(34, n_p))
    shots = run.shots
    print(f"{len(shots)} synthetic shots (R1, {len(shots.particles)} particles x 10 repetitions, 2000 samples, 1 MHz)")
    P = align.process(shots)
    v_nom = run.experiment.striker.velocity_m_s
    v_alt = 1.01 * v_nom                       # not the v0 align.process rescaled to: stitch interpolates
    stitch.stitch(P, v0_nominal=v_alt)         # warm (kernel table, compiled loop, sim import)
    naive_sinc_stitch(P, v_alt)
    best = {"process": np.inf, "stitch": np.inf, "stitch (reuse)": np.inf, "naive sinc": np.inf,
            "naive cubic": np.inf}
    for _ in range(args.repeat):
        t0 = time.perf_counter(); P = align.process(shots); t1 = time.perf_counter()
        best["process"] = min(best["process"], t1 - t0)
        t0 = time.perf_counter(); m_alt = stitch.stitch(P, v0_nominal=v_alt); t1 = time.perf_counter()
        best["stitch"] = min(best["stitch"], t1 - t0)
        t0 = time.perf_counter(); m = stitch.stitch(P); t1 = time.perf_counter()
        best["stitch (reuse)"] = min(best["stitch (reuse)"], t1 - t0)
        t0 = time.perf_counter(); ref = naive_sinc_stitch(P, v_alt); t1 = time.perf_counter()
        best["naive sinc"] = min(best["naive sinc"], t1 - t0)
        t0 = time.perf_counter(); cub = naive_cubic_stitch(P, v_alt); t1 = time.perf_counter()
        best["naive cubic"] = min(best["naive cubic"], t1 - t0)
    n = len(P.shots)
    print(f"best of {args.repeat} (interleaved), {n} ok shots, {P.t.size} grid samples")
    for k, v in best.items():
        print(f"  {k:12s}: {v * 1e3:9.1f} ms  ({v / n * 1e3:.3f} ms/shot)")
    print(f"  ratio naive sinc / stitch : {best['naive sinc'] / best['stitch']:.1f}x "
          f"(max |difference| {np.nanmax(np.abs(ref - m_alt.v)):.2e} m/s)")
    print(f"  ratio naive cubic / stitch: {best['naive cubic'] / best['stitch']:.1f}x "
          f"(max |difference| {np.nanmax(np.abs(cub - m_alt.v)):.2e} m/s, peak |v| {np.nanmax(np.abs(m_alt.v)):.3f} m/s)")
    print(f"  process + stitch: {(best['process'] + best['stitch (reuse)']) * 1e3:.0f} ms")

    # accuracy against the synthetic truth
    noisy = synth.generate("R1", repetitions=10, particles=list(range(1, 11)), seed=7,
                           config=synth.SynthConfig(trigger_noise_V=25e-3))
    for label, r in (("default trigger noise (5 mV)", run), ("5x trigger noise (25 mV)", noisy)):
        eh, et = impact_errors(r, "hertz"), impact_errors(r, "threshold")
        print(f"impact moment, {label}, {eh.size} shots: hertz RMS {np.sqrt(np.mean(eh ** 2)):.3f} samples "
              f"(bias {eh.mean():+.3f}, max |e| {np.abs(eh).max():.3f}); threshold RMS {np.sqrt(np.mean(et ** 2)):.3f} "
              f"(bias {et.mean():+.3f}, std {et.std():.3f})")
    clean = run.truth["clean"]
    tc, vc = np.asarray(clean["t_s"]), np.asarray(clean["velocity_m_s"])
    cos = math.cos(math.radians(run.experiment.ldv.angle_deg))
    sig = {(s["particle"], s["repetition"]): s["ldv_noise_V"] * run.experiment.ldv.scale_m_s_per_V / cos
           for s in run.truth["shots"]}
    for name, mm in (("rescaled", m), ("raw", stitch.stitch(P, rescale=False))):
        ratios = []
        for i, p in enumerate(mm.particles):
            tr = np.interp(mm.t, tc, vc[list(clean["particles"]).index(p)], left=0.0)
            k = int(np.argmax(tr > 0.1 * tr.max()))
            kp = k + int(np.argmax(tr[k:k + 80]))
            w = slice(max(k - 20, 0), kp + 40)
            for j, rep in enumerate(mm.repetitions):
                ratios.append(np.sqrt(np.mean((mm.v[j, i, w] - tr[w]) ** 2)) / sig[(int(p), int(rep))])
        ratios = np.asarray(ratios)
        print(f"stitched ({name}) vs clean truth, leading pulse: RMS/sigma median {np.median(ratios):.2f}, "
              f"90th pct {np.percentile(ratios, 90):.2f}, max {ratios.max():.2f} ({ratios.size} traces)")


if __name__ == "__main__":
    main()
