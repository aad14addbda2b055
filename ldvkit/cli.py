"""The ``ldvkit`` command: a thin dispatcher over ``ldvkit.commands.<name>`` modules.

Each command module provides ``add_parser(subparsers)`` (registering its sub-parser and
options, importing nothing heavy) and ``run(args) -> int`` (the exit code).  Errors that
users cause (bad files, bad options) are printed as one line, without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = ("simulate", "synth", "inspect", "report")
COMMANDS += ("sweep",)                     # issue 10: ldvkit.commands.sweep
COMMANDS += ("paper",)                     # issue 11: ldvkit.commands.paper
COMMANDS += ("init",)                      # issue 17: ldvkit.commands.init
COMMANDS += ("fit",)                       # issue 18: ldvkit.commands.fit


def build_parser() -> argparse.ArgumentParser:
    from ._version import __version__
    parser = argparse.ArgumentParser(prog="ldvkit", description=(
        "Laser Doppler vibrometer experiments on granular crystals: simulate chains, "
        "generate synthetic shots, inspect instrument files, build reports."))
    parser.add_argument("--version", action="version", version=f"ldvkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"ldvkit.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"ldvkit.commands.{name}":
                continue      # command not built yet
            raise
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


if __name__ == "__main__":       # pragma: no cover
    sys.exit(main())
