"""``ldvkit fit FOLDER [FOLDER ...] -o OUT``: fit dissipative contact laws to shot folders."""
from __future__ import annotations

import sys

__all__ = ["add_parser", "run"]

_LAWS = ("dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic", "all")


def add_parser(subparsers):
    p = subparsers.add_parser(
        "fit", help="fit dissipative contact laws to shot folders (energy budget: redistribution vs dissipation)",
        description="Compare every aligned shot, at its own striker velocity, with the simulation of its chain over "
                    "each particle's leading-pulse window (before the wall echo), weighted by the pre-impact noise; "
                    "fit the law's coefficients with scipy.optimize.least_squares and write OUT/fit.json, "
                    "OUT/fit.html (self-contained) and OUT/fit.h5 (the fitted simulation).")
    p.add_argument("folders", nargs="+", metavar="FOLDER", help="shot folders (different chains and v0 allowed)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder (not inside a FOLDER)")
    p.add_argument("--law", default="dashpot", choices=_LAWS,
                   help="contact law (default dashpot); all: every law, the best by AIC")
    p.add_argument("--drag", action="store_true", help="also fit on-site drag (its rate 1/tau, 1/s)")
    p.add_argument("--free", default="", metavar="NAME,...",
                   help="also fit some of E, light_diameter, v0 (one per v0 group), scale (not v0, scale and E "
                        "together: the Hertz degeneracy)")
    p.add_argument("--budget", action="append", default=[], metavar="FOLDER",
                   help="also give the energy budget of this folder (not fitted: simulated with each fitted law), "
                        "e.g. a resonant chain after calibrating on a monomer one; repeatable")
    p.add_argument("--diameter-tol-mm", type=float, default=0.0025, metavar="MM",
                   help="the beads' diameter tolerance (default 0.0025 mm, grade 25): each bead's own diameter "
                        "within it is a systematic error added to the uncertainties (0: diameters measured, none "
                        "added), and the prior width of the light-bead diameter with --free light_diameter")
    p.add_argument("--bootstrap", type=int, default=0, metavar="N",
                   help="bootstrap replicates, repetitions resampled within each particle (default 0: "
                        "uncertainties from the Jacobian)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    g.add_argument("--scheduler", default=None, metavar="ADDR|local", help="run the tasks on a Dask scheduler")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def run(args) -> int:
    from ..fit import DegenerateError, fit_folders     # lazy: scipy.optimize and the simulator only when fit runs
    if args.jobs < 1:
        print(f"ldvkit fit: error: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    if args.bootstrap < 0:
        print(f"ldvkit fit: error: --bootstrap must be >= 0, got {args.bootstrap}", file=sys.stderr)
        return 2
    free = [s.strip() for s in args.free.split(",") if s.strip()]
    log = None if args.quiet else (lambda s: print(f"ldvkit fit: {s}", file=sys.stderr))
    try:
        doc = fit_folders(args.folders, args.out, law=args.law, drag=args.drag, free=free, bootstrap=args.bootstrap,
                          jobs=args.jobs, scheduler=args.scheduler, budget_folders=args.budget, diameter_tol_mm=args.diameter_tol_mm,
                          seed=args.seed, log=log)
    except DegenerateError as e:
        print(f"ldvkit fit: error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:
        if any(k in str(e) for k in ("--free", "--diameter-tol-mm", "needs sim.Dissipation", "Unknown law")):
            print(f"ldvkit fit: error: {e}", file=sys.stderr)
            return 2
        raise
    if not args.quiet:
        b = doc["energy_budget"]
        print(f"ldvkit fit: best law {doc['best_law']}; at particle {b['particles'][-1]} of {b['folder']}: "
              f"redistribution {b['redistribution']['value'][-1]:.4f}, dissipation {b['dissipation']['value'][-1]:.4f}"
              f"; wrote {args.out}/fit.html")
    for w in doc["warnings"]:
        print(f"ldvkit fit: warning: {w}", file=sys.stderr)
    return 0
