"""``ldvkit sweep NAME=VALUES ... -o OUT``: a parameter sweep on a process pool or a Dask cluster.

With workers (``--jobs`` above 1, or ``--scheduler``), ``sweep.png`` is drawn in a helper process forked before
the simulator is loaded (:class:`ldvkit._pool.Helper`): it imports matplotlib and pandas while this process
loads the numba kernels, so only the drawing itself is left after the last point. With ``--jobs 1`` everything
runs in this process.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import sys
import threading
import warnings
from pathlib import Path

from .. import defaults as _dflt

__all__ = ["add_parser", "run"]


def _positions(text):
    try:
        out = [int(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected particle numbers like 40,80") from None
    if not out:
        raise argparse.ArgumentTypeError(f"{text!r}: no particle numbers")
    return out


def add_parser(subparsers):
    """Register ``sweep`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "sweep", help="run a parameter sweep of struck chains (process pool, or a Dask cluster)",
        description="Simulate every point of the product grid of NAME=VALUES (VALUES: a:b:n for n points from a "
                    "to b, both included, or a comma list) and write OUT/sweep.csv (one row per point: "
                    "parameters, metrics, status, error, wall_s), OUT/sweep.json and OUT/runs.h5 (peak-force "
                    "trains). Names: mass_ratio (m/M), light_diameter_mm, striker_mass_ratio (M0/M), v0 (m/s, "
                    "served by the Hertz rescaling of one simulation), n_beads, damping (N s/m). Re-running "
                    "the same command on OUT computes only the points not done yet. Exit 0: every point ok; "
                    "1: some failed; 2: the grid was refused (nothing ran).")
    p.add_argument("grid", nargs="+", metavar="NAME=VALUES", help="a sweep axis, e.g. mass_ratio=0.1:1:46")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder (resumed when it holds "
                                                                     "the same sweep)")
    p.add_argument("--case", default="R1", help="paper chain for the bead diameters: AR1, R1, AR2, R2 (default R1)")
    p.add_argument("--beads", type=int, default=_dflt.N_BEADS, help=f"number of beads (default {_dflt.N_BEADS})")
    p.add_argument("--t-end", type=float, default=None, metavar="S",
                   help="record length, s (default: long enough for the pulse to cross the chain)")
    p.add_argument("--v0", type=float, default=_dflt.V0_M_S, metavar="M_S",
                   help=f"impact velocity, m/s (default {_dflt.V0_M_S:g})")
    p.add_argument("--energy-at", type=_positions, default=list(_dflt.SWEEP_ENERGY_AT), metavar="P[,P...]",
                   help="particles of the leading-pulse energy columns E_lead_pP (default "
                        + ",".join(map(str, _dflt.SWEEP_ENERGY_AT)) + ")")
    p.add_argument("--store-maps", action="store_true",
                   help="also save each point's whole simulation as OUT/maps/NNNNNN.h5 (big)")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the CPUs; 1 runs in this process); with --scheduler local "
                        "the Dask workers")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                   help="run on Dask: 'local' starts a LocalCluster of --jobs workers, tcp://host:8786 uses a "
                        "running scheduler (needs ldvkit[dask])")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary line")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def _figure_needed(out) -> bool:
    """False when OUT already holds a finished sweep and its figure (a re-run computes and draws nothing)."""
    from ..sweep.outputs import JSON_NAME, PNG_NAME  # lazy: the sweep package only once the command runs
    out = Path(out)
    if not (out / PNG_NAME).is_file():
        return True
    try:
        return json.loads((out / JSON_NAME).read_text(encoding="utf-8")).get("complete") is not True
    except (OSError, ValueError, AttributeError):
        return True


def _prepare_figure():
    """In the figure helper: the imports of :func:`ldvkit.sweep.outputs.write_figure`, before it is called."""
    import pandas  # noqa: F401  # lazy: the helper's whole job, while the parent loads the kernels (the frame)

    from .. import plot  # noqa: F401  # lazy: as pandas (matplotlib)


def _figure_helper(args):
    """A :class:`~ldvkit._pool.Helper` for sweep.png when the sweep runs on workers and will draw a figure,
    else None (``--jobs 1``; a finished sweep; a process with other threads, where a fork is not safe)."""
    from .._pool import Helper  # lazy: multiprocessing only once the command runs (--help stays light)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if (args.scheduler is None and jobs <= 1) or threading.active_count() > 1 or not _figure_needed(args.out):
        return None
    try:
        return Helper(_prepare_figure)
    except (RuntimeError, OSError):                  # no fork here: draw in this process
        return None


def _draw(helper, png, df):
    """Write sweep.png (:func:`~ldvkit.sweep.outputs.write_figure`) in `helper`, or here without one (or when
    it has died)."""
    from ..sweep.outputs import write_figure  # lazy: as in _figure_needed
    swept = list((df.attrs.get("info") or {}).get("grid") or []) or None
    attrs, df.attrs = df.attrs, {}     # the figure needs the rows, not the per-point arrays: neither sent nor
    try:                               # deep-copied (pandas copies attrs into every frame derived from one)
        rows = df.copy(deep=False)
    finally:
        df.attrs = attrs
    if helper is not None:
        with contextlib.suppress(ChildProcessError):
            return helper.call(write_figure, png, rows, swept=swept)
    return write_figure(png, rows, swept=swept)


def run(args) -> int:
    from ..sweep import GridError, SweepWarning, dask_executor  # lazy: the sweep package only when it runs
    helper = _figure_helper(args)            # before the simulator's kernels load: they take the time it needs
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", SweepWarning)
            default_show = warnings.showwarning

            def show(message, category, *rest, **kw):
                if issubclass(category, SweepWarning):     # a sweep's own warning: one line, before the run
                    print(f"ldvkit sweep: warning: {message}", file=sys.stderr)
                else:
                    default_show(message, category, *rest, **kw)
            warnings.showwarning = show
            return _run(args, GridError, dask_executor, helper)
    finally:
        if helper is not None:
            helper.close()


def _run(args, GridError, dask_executor, helper=None) -> int:
    from ..sweep import outputs, resolve_points, run as run_sweep  # lazy: as in run
    PNG_NAME = outputs.PNG_NAME

    command = "ldvkit sweep " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["sweep"] \
        else None
    try:
        if args.jobs is not None and args.jobs < 1:
            raise GridError(f"--jobs must be >= 1, got {args.jobs}")
        if args.scheduler is not None and args.jobs is not None and args.scheduler != "local":
            raise GridError("--jobs sets the workers of --scheduler local; a running scheduler has its own")
        opts = dict(case=args.case, n_beads=args.beads, t_end=args.t_end, v0=args.v0, energy_at=args.energy_at,
                    out=args.out, progress=not args.quiet, store_maps=args.store_maps, command=command)
        if args.scheduler is None:
            df = run_sweep(args.grid, jobs=args.jobs, **opts)
        else:
            resolve_points(args.grid, case=args.case, n_beads=args.beads, v0=args.v0, t_end=args.t_end,
                           energy_at=args.energy_at)          # refuse before a cluster is started
            with dask_executor(args.scheduler, n_workers=args.jobs) as ex:
                df = run_sweep(args.grid, executor=ex, **opts)
        png = Path(args.out) / PNG_NAME
        if df.attrs.get("info", {}).get("n_run") or not png.is_file():
            png = _draw(helper, png, df)      # (a finished sweep resumed keeps its figure: no matplotlib import)
    except GridError as e:
        if getattr(args, "debug", False):
            raise
        print(f"ldvkit sweep: refused: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ldvkit sweep: interrupted; the points finished so far are in {args.out}/sweep.csv, the same "
              "command resumes", file=sys.stderr)
        raise
    n_failed = int((df["status"] != "ok").sum())
    if not args.quiet:
        print(f"ldvkit sweep: {len(df) - n_failed} of {len(df)} points ok, {n_failed} failed; "
              f"wrote {args.out}/sweep.csv" + (f" and {PNG_NAME}" if png is not None else ""))
    if n_failed and not args.quiet:
        for _, r in df[df["status"] != "ok"].head(5).iterrows():
            print(f"  failed: {r['error']}", file=sys.stderr)
    return 1 if n_failed else 0
