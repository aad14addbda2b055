"""``ldvkit report FOLDER -o OUT``: the HTML report, summary.json, stitched.h5 and figures of a shot folder."""
from __future__ import annotations

import argparse
import sys
from collections import defaultdict

from ..defaults import CHECKS, DPI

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
    p.add_argument("--format", dest="formats", type=_formats, default=("png",), metavar="FMT[,FMT]",
                   help="figure files in OUT/figures: png (always; the page embeds it), svg, pdf, e.g. png,svg,pdf")
    p.add_argument("--min-ok", dest="min_ok", type=_fraction, default=None, metavar="FRACTION",
                   help=f"fewer ok shots than this fraction is an error-severity check (exit 3; default "
                        f"[checks] min_ok, else {CHECKS['min_ok']:g})")
    p.add_argument("--fit", metavar="LAW", default=None,
                   choices=("dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic", "all"),
                   help="also fit a dissipative contact law (ldvkit fit) and add its section: the energy budget "
                        "(redistribution vs dissipation) and the fitted model beside the lossless one")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars, no summary line")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def _formats(text):
    names = tuple(dict.fromkeys(x.strip().lower() for x in str(text).split(",") if x.strip()))
    bad = [n for n in names if n not in ("png", "svg", "pdf")]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown figure format(s) {bad or [text]}; use png, svg, pdf "
                                         f"(comma separated)")
    return names


def _fraction(text):
    try:
        f = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}") from None
    if not 0 < f <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}")
    return f


def _ranges(numbers) -> str:
    """``[1, 2, 3, 5, 8, 9]`` -> ``"1-3, 5, 8-9"``."""
    ns = sorted(set(numbers))
    out, i = [], 0
    while i < len(ns):
        j = i
        while j + 1 < len(ns) and ns[j + 1] == ns[j] + 1:
            j += 1
        out.append(str(ns[i]) if i == j else f"{ns[i]}-{ns[j]}")
        i = j + 1
    return ", ".join(out)


def rejection_groups(shots) -> list[str]:
    """One line per rejection reason (the text up to its first ':' or '(' names the cause), commonest first:
    ``"61 shots: alignment disagrees with its repetitions (particles 8-34)"``."""
    groups = defaultdict(list)
    for e in shots:
        if e.get("status") != "rejected":
            continue
        reason = str(e.get("reason") or "rejected")
        head = reason.split(" (")[0].split(": ")[0] if not reason.startswith("unreadable") else "unreadable"
        groups[head].append(e.get("particle"))
    lines = []
    for head, ps in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        known = [p for p in ps if p is not None]
        where = f" (particles {_ranges(known)})" if known else ""
        lines.append(f"{len(ps)} shot{'s' if len(ps) != 1 else ''}: {head}{where}")
    return lines


def run(args) -> int:
    # imported here, not at the top: `ldvkit --help` and the other commands must not load numba/matplotlib
    from ..report.build import build_report, parse_window     # lazy: numba, matplotlib, h5py only when it runs
    t_window = parse_window(args.window)
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    summary = build_report(args.folder, args.out, compare_sim=args.compare_sim, rescale=args.rescale,
                           method=args.method, t_window=t_window, jobs=args.jobs, progress=not args.quiet, dpi=args.dpi,
                           min_ok=args.min_ok, formats=args.formats, fit=args.fit)
    checks = summary.get("checks", [])
    errors = [c for c in checks if c["severity"] == "error"]
    if not args.quiet:
        print(f"ldvkit report: {summary['n_ok']} of {summary['n_shots']} shots ok "
              f"({summary['n_rejected']} rejected); wrote {args.out}/report.html", file=sys.stderr)
    # errors and warnings are printed even with -q (it silences progress, never problems)
    for c in checks:
        if c["severity"] in ("error", "warning"):
            print(f"ldvkit report: {c['severity']} [{c['code']}]: {c['message']}", file=sys.stderr)
    if not args.quiet:
        for line in rejection_groups(summary.get("shots", [])):
            print(f"  rejected: {line}", file=sys.stderr)
    return 3 if errors else 0
