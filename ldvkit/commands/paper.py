"""``ldvkit paper -o OUT``: regenerate the paper's figures and check its quantitative claims."""
from __future__ import annotations

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    """Register ``paper`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "paper", help="reproduce the paper's figures and quantitative claims",
        description="Simulate the paper's chains, run the mass-ratio and striker sweeps, process the measured "
                    "shot folders and write OUT/paper.html (self-contained), OUT/claims.json, OUT/figures/*.png "
                    "and OUT/data.h5. Exits 0 when everything was written, whatever the claims say.")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder (created; an earlier "
                   "'ldvkit paper' output there is replaced, any other non-empty folder refused)")
    p.add_argument("--quick", action="store_true",
                   help="shorter chains (150 beads, 8 ms) and coarser sweeps, for tests and a first look; the claims "
                        "about AR5..AR8 are then reported as not reproduced")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the CPUs, at most 4)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                   help="run on Dask: 'local' (a LocalCluster of --jobs workers) or a scheduler address")
    p.add_argument("--measured", default=None, metavar="DIR",
                   help="folder holding the measured shot folders AR1, R1, AR2, R2 (default: the bundled sample_data, "
                        "synthetic experiments made from the simulator)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def run(args) -> int:
    """Run the reproduction; returns 0 when every output was written."""
    from ..paper import run_paper     # lazy: the paper's simulations and figures only when it runs
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    summary = run_paper(args.out, quick=args.quick, jobs=args.jobs, scheduler=args.scheduler,
                        measured=args.measured, progress=not args.quiet)
    if not args.quiet:
        claims = summary["claims"]
        n_ok = sum(c["pass"] for c in claims)
        print(f"ldvkit paper: {n_ok} of {len(claims)} claims reproduced "
              f"({summary['timings_s']['total_s']:.0f} s); wrote {args.out}/paper.html")
        for c in claims:
            if not c["pass"]:
                print(f"  not reproduced: {c['id']}")
    return 0
