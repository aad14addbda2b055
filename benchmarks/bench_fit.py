"""Benchmark of ``ldvkit fit`` against serial (prints what benchmarks/README.md records).

Run:  python benchmarks/bench_fit.py [--jobs 2] [--quick] [--folder DIR] [--cases 1,2,3] [--diameter-tol-mm MM]

The folder: a synthetic R1 chain (34 beads, every particle, 5 repetitions, dashpot c = 4.449 N s/m,
1.2 ms records; ``--quick``: 2 repetitions), written to a temporary folder unless ``--folder`` names one.
Each case runs serially (``jobs=1``) and on the process pool (``--jobs``), both after one warm-up fit (numba
cache, imports); wall times are of :func:`ldvkit.fit.run.compute` (read, align, fit, budget; no page).

1. one law (dashpot), two free parameters (c and the light-bead diameter, plus the time-offset nuisance);
   target < 20 s on 2 cores;
2. ``--law all`` (the five laws); target < 1 min;
3. 100 bootstrap replicates of case 1 (``--quick``: 20); target < 3 min.

``--diameter-tol-mm`` passes the fit's option (default: the fit's, 0.0025 mm; 0 leaves out the diameters'
systematic error, one evaluation per bead per law): run a case with and without it to see what that part costs.
"""
from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path
from _machine import machine         # benchmarks/_machine.py (the script's folder is on sys.path)


def cpu_s():
    """CPU seconds (user + system) of this process and its finished children (the pool's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="2 repetitions, 20 bootstrap replicates")
    ap.add_argument("--folder", default=None, help="an existing shot folder instead of the synthetic R1 one")
    ap.add_argument("--cases", default="1,2,3", help="which cases to run (default 1,2,3)")
    ap.add_argument("--diameter-tol-mm", type=float, default=None, help="the fit's option (default: the fit's)")
    args = ap.parse_args()

    from ldvkit.fit.run import compute
    from ldvkit.synth import SynthConfig, make_folder

    reps = 2 if args.quick else 5
    n_boot = 20 if args.quick else 100
    tmp = None
    if args.folder is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_fit-")
        folder = Path(tmp.name) / "r1"
        t0 = time.perf_counter()
        make_folder("R1", folder, repetitions=reps, seed=21, config=SynthConfig(damping=4.449, post_trigger_s=1.2e-3))
        print(f"folder: R1, 34 beads x {reps} repetitions, dashpot 4.449 N s/m ({time.perf_counter() - t0:.1f} s to "
              f"write)")
    else:
        folder = Path(args.folder)
        print(f"folder: {folder}")
    print(machine())
    compute([folder], law="dashpot")                 # warm-up: numba cache, imports
    cases = {"1": ("one law, two free", dict(law="dashpot", free=["light_diameter"])),
             "2": ("--law all", dict(law="all")),
             "3": (f"{n_boot} bootstrap replicates", dict(law="dashpot", free=["light_diameter"], bootstrap=n_boot))}
    extra = {} if args.diameter_tol_mm is None else {"diameter_tol_mm": args.diameter_tol_mm}
    if extra:
        print(f"--diameter-tol-mm {args.diameter_tol_mm:g}")
    for key in args.cases.split(","):
        name, kw = cases[key]
        kw = dict(kw, **extra)
        row = []
        for jobs in (1, args.jobs):
            t0, c0 = time.perf_counter(), cpu_s()
            doc = compute([folder], jobs=jobs, **kw)[0]
            wall, cpu = time.perf_counter() - t0, cpu_s() - c0
            fit_s = sum(v for k, v in doc["timings_s"].items() if k.startswith("fit_"))
            row.append((jobs, wall, fit_s, doc, cpu))
        (_, w1, f1, d1, c1), (j2, w2, f2, d2, c2) = row
        best = d2["best_law"]
        c = d2["laws"]["dashpot"]["parameters"]["c"] if "dashpot" in d2["laws"] else None
        print(f"{key}. {name}: serial {w1:.1f} s (fits {f1:.1f} s), jobs={j2} {w2:.1f} s (fits {f2:.1f} s), "
              f"speed-up {w1 / w2:.2f}x; CPU {c1:.1f} / {c2:.1f} s; load {os.getloadavg()[0]:.1f}; best {best}"
              + (f", c = {c['value']:.4f} +- {c['stderr']:.2g} N s/m" if c else "")
              + (", AIC " + ", ".join(f"{n} {e['aic']:.1f}" for n, e in d2["laws"].items()) if key == "2" else ""))
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
