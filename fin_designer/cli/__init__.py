"""Command-line interface: parse flags, call one library function per command, print.

Each subcommand lives in its own module in this package and defines::

    NAME = "simulate"        # the subcommand
    ORDER = 20               # position in `fin-designer --help`
    HELP = "one line"        # shown in the command list
    def add_arguments(parser): ...
    def run(args) -> int: ...   # converts units, calls ONE library function, prints

Modules are discovered automatically, so adding a command touches only its own file.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import traceback

from fin_designer import __version__
from fin_designer.errors import FinDesignerError


def _command_modules():
    mods = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            mods.append(mod)
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.NAME))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fin-designer",
        description="Design a robotic fish's flexible caudal fin: simulate, optimise (NSGA-II), "
        "calibrate the printer and export multi-material print files. SI inside; flags carry "
        "their units (cm, GPa, Hz, rad) in their help.",
    )
    parser.add_argument("--version", action="version", version=f"fin-designer {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show full tracebacks on errors")
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `fin-designer` console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except FinDesignerError as exc:
        if debug:
            traceback.print_exc()
        print(f"fin-designer: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("fin-designer: interrupted; finished work is kept (studies continue with --resume)", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
