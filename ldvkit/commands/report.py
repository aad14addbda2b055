"""``ldvkit report FOLDER -o OUT``: the HTML report, summary.json, stitched.h5 and figures of a shot folder."""
from __future__ import annotations

import argparse

from ..defaults import DPI

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    p = subparsers.add_parser(
        "report", help="build the report of a folder of shots",
        description="Read every shot in FOLDER, find impacts, align and stitch the surface map, analyse it and "
                    "write OUT/report.html (self-contained), OUT/summary.json, OUT/stitched.h5 and "
                    "OUT/figures/*.png. FOLDER is never modified; an existing report in OUT is replaced.")
    p.add_argument("folder", metavar="FOLDER", help="shot folder (experiment.toml, optional shots.csv, shot files)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder (not inside FOLDER)")
    p.add_argument("--compare-sim", dest="compare_sim", action=argparse.BooleanOptionalAction, default=None,
                   help="overlay the bundled simulator's prediction for the described chain "
                        "(default: on when the chain can be simulated)")
    p.add_argument("--raw", dest="rescale", action="store_false",
                   help="stitch raw shots instead of Hertz-rescaling each to the nominal impact velocity")
    p.add_argument("--method", default="hertz", help="impact-detection method (default: hertz)")
    p.add_argument("--window", metavar="T0,T1", default=None,
                   help="common time window, seconds after the impact (e.g. -1e-4,4e-3); default: the span every "
                        "ok shot's record covers (the report states the window used and why)")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="worker processes for alignment, simulation and figures (default: the CPUs, at most 4; "
                        "1 runs everything in this process)")
    p.add_argument("--dpi", type=float, default=DPI, help=f"PNG resolution, dots per inch (default {DPI:g})")
    p.add_argument("--fit", metavar="LAW", default=None,
                   choices=("dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic", "all"),
                   help="also fit a dissipative contact law (ldvkit fit) and add its section: the energy budget "
                        "(redistribution vs dissipation) and the fitted model beside the lossless one")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars, no summary line")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def run(args) -> int:
    # imported here, not at the top: `ldvkit --help` and the other commands must not load numba/matplotlib
    from ..report.build import build_report, parse_window
    t_window = parse_window(args.window)
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    summary = build_report(args.folder, args.out, compare_sim=args.compare_sim, rescale=args.rescale,
                           method=args.method, t_window=t_window, jobs=args.jobs, progress=not args.quiet, dpi=args.dpi,
                           fit=args.fit)
    if not args.quiet:
        print(f"ldvkit report: {summary['n_ok']} of {summary['n_shots']} shots ok "
              f"({summary['n_rejected']} rejected); wrote {args.out}/report.html")
    return 0
