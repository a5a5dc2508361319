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
import difflib
import importlib
import logging
import pkgutil
import re
import sqlite3
import sys
import traceback
import warnings

from fin_designer import __version__
from fin_designer.errors import FinDesignerError, StaleSourceWarning, Terminated
from fin_designer.fileio import disk_full, io_error


def _command_modules():
    mods = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            mods.append(mod)
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.NAME))


class ArgumentError(Exception):
    """A command-line mistake: printed as one line (no usage block), exit status 2."""

    def __init__(self, message: str, parser: argparse.ArgumentParser):
        super().__init__(message)
        self.parser = parser


class _Parser(argparse.ArgumentParser):
    """argparse without abbreviations (``--amplitud`` is not ``--amplitude``) whose errors are
    raised, so :func:`main` can print them as one line with a "did you mean"."""

    def __init__(self, *args, **kwargs):
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise ArgumentError(message, self)


def _options(parser: argparse.ArgumentParser) -> list[str]:
    return [o for a in parser._actions for o in a.option_strings if o.startswith("--")]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return dict(a.choices)
    return {}


def _one_line(exc: ArgumentError, parser: argparse.ArgumentParser, argv: list[str]) -> str:
    """The argument error as one line: what is wrong, a suggestion when one is close, where help is."""
    commands = _subparsers(parser)
    target = exc.parser
    command = next((a for a in argv if a in commands), None)
    if target is parser and command is not None:
        target = commands[command]  # "unrecognized arguments" is reported by the top parser
    message = str(exc)
    hints = []
    bad = re.findall(r"(?<![\w-])(--?[A-Za-z][\w-]*)", message.split(":", 1)[1]) if message.startswith(
        "unrecognized arguments") else []
    options = {o[2:]: o for o in _options(target)}
    for word in bad:
        stem = word.split("=")[0].lstrip("-")
        close = difflib.get_close_matches(stem, list(options), n=1, cutoff=0.6)
        longer = sorted(o for o in options if o.startswith(stem) and o != stem)  # an abbreviation
        if close and longer and not close[0].startswith(stem):
            close = difflib.get_close_matches(stem, longer, n=1, cutoff=0.0)  # the flag it abbreviates
        if close:
            hints.append(f"did you mean {options[close[0]]}?"
                         + (" (flags are never abbreviated)" if close[0].startswith(stem) else ""))
        elif longer:
            hints.append(f"did you mean {' or '.join(options[o] for o in longer[:5])}? (flags are never abbreviated)")
    m = re.search(r"invalid choice: '([^']*)'", message)
    if m and target is parser:
        close = difflib.get_close_matches(m.group(1), list(commands), n=1, cutoff=0.5)
        names = sorted({p.prog.split()[-1] for p in commands.values()})  # aliases suggest their command
        message = f"unknown command '{m.group(1)}'"
        hints.append(f"did you mean '{commands[close[0]].prog.split()[-1]}'?" if close
                     else f"commands: {', '.join(names)}")
    prog = target.prog
    hints.append(f"see `{prog} --help`")
    return f"{prog}: error: {message}; {'; '.join(hints)}"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fin-designer",
        description="Design a robotic fish's flexible caudal fin: simulate, optimise (NSGA-II), "
        "calibrate the printer and export multi-material print files. SI inside; flags carry "
        "their units (cm, GPa, Hz, rad) in their help.",
    )
    parser.add_argument("--version", action="version", version=f"fin-designer {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           aliases=getattr(mod, "ALIASES", ()))
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show full tracebacks on errors")
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run, _resume_hint=getattr(mod, "RESUME_HINT", "studies continue with --resume"))
    return parser


def _warn_once_per_line() -> None:
    """Inside ``warnings.catch_warnings()``: print each distinct StaleSourceWarning once, as one line
    (a command may read the same calibration or solutions file several times)."""
    shown: set[str] = set()
    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, StaleSourceWarning):
            return original(message, category, filename, lineno, file, line)
        if str(message) not in shown:
            shown.add(str(message))
            print(f"fin-designer: warning: {message}", file=sys.stderr)

    warnings.simplefilter("always", StaleSourceWarning)
    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `fin-designer` console script; returns the process exit code."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(argv)
    except ArgumentError as exc:
        print(_one_line(exc, parser, argv), file=sys.stderr)
        return 2
    debug = getattr(args, "debug", False)
    # the library's own logger says whether third-party logging (Dask's reconnect tracebacks) is shown
    logging.getLogger("fin_designer").setLevel(logging.DEBUG if debug else logging.WARNING)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    hint = args._resume_hint
    try:
        with warnings.catch_warnings():
            _warn_once_per_line()
            return int(args._run(args) or 0)
    except BrokenPipeError:
        return 0
    except (FinDesignerError, sqlite3.DatabaseError, OSError, KeyboardInterrupt) as exc:
        if debug:
            traceback.print_exc()
            if getattr(exc, "detail", None):
                print(exc.detail, file=sys.stderr)
        line, code = _failure(exc, hint)
        print(line, file=sys.stderr)
        return code


def _failure(exc: BaseException, hint: str) -> tuple[str, int]:
    """The one line and the exit status of an error that reached :func:`main` (``hint``: how the
    command continues)."""
    if isinstance(exc, Terminated):
        return f"fin-designer: error: stopped by SIGTERM; finished work is kept ({hint})", exc.exit_code
    if isinstance(exc, FinDesignerError):
        return f"fin-designer: error: {exc}", exc.exit_code
    if isinstance(exc, KeyboardInterrupt):
        return f"fin-designer: interrupted; finished work is kept ({hint})", 130
    if isinstance(exc, sqlite3.DatabaseError):  # a read the store's own guards did not cover: still one line
        if disk_full(exc):  # a full disk is not damage
            return f"fin-designer: error: the disk is full ({exc}); free space, then continue ({hint})", 1
        return (f"fin-designer: error: a study database cannot be read ({exc}); it is damaged: move it aside "
                "and run the study again, or restore it from a backup (--debug shows which file)", 1)
    # an I/O failure no layer words itself (a backstop; fileio names the common ones)
    where = exc.filename if getattr(exc, "filename", None) is not None else "a file"
    more = f" ({hint})" if disk_full(exc) else ""
    return f"fin-designer: error: {io_error(where, exc, 'use')}{more}", 1
