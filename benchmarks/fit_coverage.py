"""How often ``ldvkit fit``'s 95 % intervals hold the truth, on synthetic folders of known law (no timing).

Run:  python benchmarks/fit_coverage.py [--case AR1] [--law dashpot:c=4.449] [--folders 20] [--seed 100]
                                        [--scatter-mm 0.0025] [--diameter-tol-mm 0.0025] [--bootstrap N] [--jobs 1]
                                        [--classical]

Each folder is :func:`ldvkit.synth.make_folder` (16 beads, every particle, 5 repetitions, 0.8 ms records, seeds
``seed``, ``seed + 1``, ...; ``--scatter-mm``: each bead's own diameter uniform within +- that, as a real chain) with
the law given; :func:`ldvkit.fit.run.compute` fits the same law with its default data, weights and options. For the
law's coefficient it prints, over the folders, how many intervals held the truth and the rms of
``z = (value - truth) / stderr``, for the statistical part alone (``stderr_parts[...]["statistical"]``: shot-robust,
or the bootstrap's spread) and for the total (with the diameters' part, ``--diameter-tol-mm``). A calibrated
interval holds the truth 95 % of the time (19 of 20) with rms z ~ 1. ``--classical`` also fits each folder once
more with :mod:`ldvkit.fit.engine` directly and counts the classical intervals, ``(J^T J)^-1`` scaled by chi2_reduced
> 1, which the shot-robust ones replaced. Recorded in benchmarks/README.md ("fit").
"""
from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from _machine import machine         # benchmarks/_machine.py (the script's folder is on sys.path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="AR1")
    ap.add_argument("--law", default="dashpot:c=4.449", help="NAME:PARAM=VALUE, as ldvkit synth --dissipation")
    ap.add_argument("--folders", type=int, default=20)
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--scatter-mm", type=float, default=0.0, help="the synth folders' diameter scatter (mm)")
    ap.add_argument("--diameter-tol-mm", type=float, default=0.0025, help="the fit's option")
    ap.add_argument("--bootstrap", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--classical", action="store_true", help="also count the classical (J^T J)^-1 intervals")
    args = ap.parse_args()

    import numpy as np
    from ldvkit.fit import build_problem, engine
    from ldvkit.fit import data as fdata
    from ldvkit.fit.run import compute
    from ldvkit.synth import SynthConfig, make_folder

    name, _, rest = args.law.partition(":")          # the law's text, as SynthConfig takes it: one coefficient
    pname, _, pval = rest.partition("=")
    truth = float(pval)
    print(machine())
    print(f"{args.case}, 16 beads x 5 repetitions, {args.law}, scatter {args.scatter_mm:g} mm, fit with "
          f"--diameter-tol-mm {args.diameter_tol_mm:g}" + (f", --bootstrap {args.bootstrap}" if args.bootstrap else ""))
    rows, classical = [], []
    with tempfile.TemporaryDirectory(prefix="fit_coverage-") as tmp:
        for k in range(args.folders):
            folder = Path(tmp) / f"f{k}"
            make_folder(args.case, folder, repetitions=5, n_beads=16, seed=args.seed + k,
                        config=SynthConfig(dissipation=args.law, post_trigger_s=0.8e-3, diameter_tol_mm=args.scatter_mm))
            doc = compute([folder], law=name, diameter_tol_mm=args.diameter_tol_mm, bootstrap=args.bootstrap,
                          jobs=args.jobs, seed=k)[0]
            e = doc["laws"][name]
            p = e["parameters"][pname]
            stat = e["stderr_parts"][pname]["statistical"]
            lo, hi = p["ci95"]
            z_tot, z_stat = (p["value"] - truth) / p["stderr"], (p["value"] - truth) / stat
            rows.append((lo <= truth <= hi, abs(z_stat) <= 1.96, z_tot, z_stat))
            if args.classical:
                pb = build_problem(fdata.load([folder]), name)
                res = engine.fit_problem(pb)
                j = pb.names.index(pname)
                cov_i = np.linalg.pinv(res["J"].T @ res["J"])
                se_cl = math.sqrt(cov_i[j, j] * max(res["chi2_reduced"], 1.0)) * pb.params[j].typical
                classical.append((res["values"][j] - truth) / se_cl)
            print(f"  seed {args.seed + k}: {pname} = {p['value']:.5g} +- {p['stderr']:.2g} (statistical {stat:.2g}), "
                  f"z {z_tot:+.2f} ({z_stat:+.2f})", flush=True)
    n = len(rows)
    rms = lambda zs: math.sqrt(sum(z * z for z in zs) / len(zs))   # noqa: E731
    print(f"statistical part alone: {sum(r[1] for r in rows)}/{n} within 1.96 stderr, rms z {rms([r[3] for r in rows]):.2f}")
    if classical:
        print(f"classical (J^T J)^-1: {sum(abs(z) <= 1.96 for z in classical)}/{n} within 1.96 stderr, "
              f"rms z {rms(classical):.2f}")
    print(f"total (the fit's ci95): {sum(r[0] for r in rows)}/{n} inside, rms z {rms([r[2] for r in rows]):.2f}")


if __name__ == "__main__":
    main()
