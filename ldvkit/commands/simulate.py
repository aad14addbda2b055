"""``ldvkit simulate``: run the Hertzian chain simulator on a paper chain, or on the chain and striker of an
``experiment.toml`` (``--experiment``), and write its HDF5 result."""

from __future__ import annotations

import argparse
import sys
import time

from ..defaults import V0_M_S
from ..experiment import read_experiment


class _Given(argparse.Action):
    """Store the value and remember that it was given (``--v0`` overrides the experiment's velocity only then)."""
    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        setattr(namespace, f"{self.dest}_given", True)


def add_parser(subparsers):
    """Register ``simulate`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate a struck diatomic chain (paper cases AR1, R1, AR2, R2)",
        description="Simulate a paper chain struck at bead 1 and write the result as HDF5 "
                    "(layout in DESIGN.md). Prints the relative total-energy error at the end.")
    p.add_argument("--case", default=None, help="paper chain: AR1, R1, AR2 or R2 (default R1)")
    p.add_argument("--experiment", metavar="TOML", default=None,
                   help="simulate the chain and striker of this experiment.toml (beads, sensor mass, wall, "
                        "material, striker diameter and velocity) instead of a paper chain")
    p.add_argument("--beads", type=int, default=None,
                   help="number of beads (default: the paper table's, 32/34/38/39)")
    p.add_argument("--t-end", type=float, default=20e-3, help="simulated time, s (default 0.02)")
    p.add_argument("--dt", type=float, default=1e-7, help="time step, s (default 1e-7)")
    p.add_argument("--method", default="rk4", help="rk4 (default), rkn4 or verlet")
    p.add_argument("--sample-rate", type=float, default=1e6, help="output sampling rate, Hz (default 1e6)")
    p.add_argument("--v0", type=float, default=V0_M_S, action=_Given,
                   help=f"striker velocity, m/s (default {V0_M_S:g}; with --experiment, its striker velocity)")
    p.add_argument("-o", "--out", required=True, help="output HDF5 file")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    return p


def run(args) -> int:
    """Run the simulation described by ``args``; returns the exit code."""
    import sim       # lazy: the CLI's start-up loads no sim (tests/test_import_contracts.py)

    quiet = bool(getattr(args, "quiet", False))
    experiment = getattr(args, "experiment", None)
    if experiment is not None:
        if args.case is not None or args.beads is not None:
            print("ldvkit simulate: --experiment gives the chain; leave out --case and --beads", file=sys.stderr)
            return 2
        try:
            ex = read_experiment(experiment)
        except (OSError, ValueError) as e:
            print(f"ldvkit simulate: {e}", file=sys.stderr)
            return 2
        chain = ex.chain.to_sim()
        given = getattr(args, "v0_given", False)
        striker = sim.Striker(velocity=args.v0 if given else ex.striker.velocity_m_s, radius=ex.striker.radius_m)
    else:
        chain = sim.paper_chain(args.case or "R1", n_beads=args.beads)
        striker = sim.Striker(velocity=args.v0)
    steps = args.t_end / args.dt * max(chain.n_beads, 1)
    t0 = time.perf_counter()
    res = sim.simulate(chain, t_end=args.t_end, striker=striker, dt=args.dt,
                       method=args.method, sample_rate=args.sample_rate,
                       progress=(not quiet) and steps > 2e7 and sys.stderr.isatty())
    elapsed = time.perf_counter() - t0
    err = res.energy_error()
    res.save(args.out)
    if not quiet:
        print(f"{chain.name or experiment}: {chain.n_beads} beads, {args.t_end:g} s, {res.method} dt={res.dt:g} s, "
              f"{res.n_t} samples at {res.sample_rate:g} Hz in {elapsed:.2f} s -> {args.out}")
        print(f"energy error: {err:.3e}")
    return 0
