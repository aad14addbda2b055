"""The ``ldvkit`` command: a thin dispatcher over ``ldvkit.commands.<name>`` modules.

Each command module provides ``add_parser(subparsers)`` (registering its sub-parser and
options, importing nothing heavy) and ``run(args) -> int`` (the exit code).  Errors that
users cause (bad files, bad options) are printed as one line, without a traceback.
"""
from __future__ import annotations

import argparse
import atexit
import os
import sys
import threading

from ._version import __version__
from .commands import fit, init, inspect, paper, report, simulate, sweep, synth

#: The sub-commands, in the order ``ldvkit --help`` lists them (each module imports nothing heavy at the top).
COMMANDS = {"simulate": simulate, "synth": synth, "inspect": inspect, "report": report, "sweep": sweep,
            "paper": paper, "init": init, "fit": fit}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ldvkit", description=(
        "Laser Doppler vibrometer experiments on granular crystals: simulate chains, "
        "generate synthetic shots, inspect instrument files, build reports."))
    parser.add_argument("--version", action="version", version=f"ldvkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in COMMANDS.values():
        p = mod.add_parser(sub)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("ldvkit: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, KeyError) as e:
        if getattr(args, "debug", False):
            raise
        print(f"ldvkit {args.command}: error: {e}", file=sys.stderr)
        return 1


def entry() -> None:
    """The console script and ``python -m ldvkit``: :func:`main`, then a quick exit with its code.

    When :func:`main` returns, every output is written and closed (atomically, DESIGN.md), so the
    interpreter's own teardown of the modules a command loaded (numba's LLVM, matplotlib, h5py, pandas:
    0.4-1.2 s after ``ldvkit report`` on two cores, issue 21) does nothing a user needs. ``entry`` runs
    the exit handlers (:mod:`atexit`: multiprocessing's worker clean-up, logging, ``weakref.finalize``),
    flushes the standard streams and leaves with :func:`os._exit`. An exception or ``SystemExit``
    (``--help``, a usage error) leaves the normal way. Scripts and tests call :func:`main`, which never
    exits the interpreter.
    """
    rc = main()
    try:
        shutdown = getattr(threading, "_shutdown", None)   # what the interpreter does first at exit:
        if shutdown is not None:                             # join the threads that are not daemons
            shutdown()
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):      # a closed pipe (``ldvkit ... | head``): nothing left to say
                pass
        os._exit(rc)


if __name__ == "__main__":       # pragma: no cover
    entry()
