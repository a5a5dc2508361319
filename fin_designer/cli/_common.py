"""Shared flag parsers and output helpers for the CLI modules.

Every value a flag takes is parsed here into its range before any command sees it
(docs/robustness.md, "Classes"): a number is finite and between its flag's declared bounds, a
whole number between its bounds (a 25-digit ``--workers`` is refused, not passed to the OS), a
path fits the filesystem's limits (at most 4,095 bytes, each component at most 255), a scheduler
address is one this tool can connect to. Each parser carries its bounds as ``.bounds`` so a test
can walk every flag of every command.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Any

import numpy as np

from fin_designer.errors import InputError
from fin_designer.ownership import NAME_MAX_BYTES
from fin_designer.quantities import GENES, UNITS

#: PATH_MAX of Linux (the tightest of the systems fin-designer runs on), in bytes (NAME_MAX: ownership's)
PATH_MAX_BYTES = 4095


def _fmt(value: float) -> str:
    return f"{value:,}" if isinstance(value, int) else f"{value:g}"


def _within(ok: bool, text: str, want: str) -> None:
    """A flag's value outside its range: argparse's one line naming the value and its range."""
    if not ok:
        raise argparse.ArgumentTypeError(f"{text!r} must be {want}")


def number(kind: str = "any", *, at_most: float, at_least: float | None = None, unit: str = ""):
    """An argparse ``type`` that parses a finite float within its flag's range: ``kind`` is
    'any', 'positive' (> 0) or 'nonnegative' (>= 0); ``at_most`` (and ``at_least``) are the
    flag's plausible bounds in the flag's own unit, ``unit`` said in the message."""
    if at_least is None:
        at_least = -at_most if kind == "any" else 0.0
    suffix = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        _within(kind != "positive" or value > 0, text, "> 0")
        _within(kind != "nonnegative" or value >= 0, text, ">= 0")
        _within(value <= at_most, text, f"at most {_fmt(at_most)}{suffix}")
        _within(value >= at_least, text, f"at least {_fmt(at_least)}{suffix}")
        return value

    parse.bounds = (at_least, at_most)
    return parse


def integer(at_least: int, at_most: int):
    """An argparse ``type`` for a whole number in [at_least, at_most] (the bound a count may have:
    a 25-digit ``--workers`` is refused here, before it reaches the OS)."""

    def parse(text: str) -> int:
        t = text.strip()
        if len(t) > 30:  # no quantity has 30 digits; int() of a 5,000-digit text is slow or refused
            raise argparse.ArgumentTypeError(f"{text[:20]!r}... ({len(t)} characters) is not a whole number in "
                                             f"{_fmt(at_least)}-{_fmt(at_most)}")
        try:
            value = int(t)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        _within(value >= at_least, text, f">= {_fmt(at_least)}")
        _within(value <= at_most, text, f"at most {_fmt(at_most)}")
        return value

    parse.bounds = (at_least, at_most)
    return parse


#: the upper bound of a whole-number flag without a tighter one of its own (a seed, a count the
#: library bounds itself with a clearer message): the largest integer SQLite and numpy store
INT64_MAX = 2**63 - 1


#: the most local worker processes a flag may ask for (a 25-digit --workers reached the OS as a
#: semaphore count); far beyond any machine's cores
MAX_WORKERS = 4096

#: each gene flag (the gene's first word) -> its upper bound in its display unit (rad, Hz, cm, cm,
#: GPa, ratio): the gene's plausible magnitude (fin_designer.quantities.GENES ``most``)
GENE_AT_MOST = {g.split("_")[0]: q.most / UNITS[q.display].to_si for g, q in GENES.items()}


def number_list(kind: str, at_most: float):
    """An argparse ``type`` for comma-separated finite numbers (each as :func:`number` of ``kind``)."""
    one = number(kind, at_most=at_most)

    def parse(text: str) -> tuple[float, ...]:
        parts = [t.strip() for t in text.split(",")]
        if not all(parts):
            raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated numbers, e.g. 0.3,0.25,0.2")
        return tuple(one(t) for t in parts)

    parse.bounds = one.bounds
    return parse


def count(at_most: int = INT64_MAX):
    """An argparse ``type`` for a positive integer at most ``at_most``."""
    return integer(1, at_most)


def whole(at_most: int = INT64_MAX):
    """An argparse ``type`` for a whole number >= 0 (a count where 0 means "none") at most ``at_most``."""
    return integer(0, at_most)


def path(text: str) -> str:
    """An argparse ``type`` for a file or directory path: refused in one line when the filesystem
    could not take it (over :data:`PATH_MAX_BYTES` as an absolute path, or a component over
    :data:`NAME_MAX_BYTES`), so no ``ENAMETOOLONG`` reaches a command; an empty path too."""
    if not text:
        raise argparse.ArgumentTypeError("an empty path; give a file or directory")
    if "\0" in text:
        raise argparse.ArgumentTypeError("a path with a NUL byte; give a file or directory")
    try:
        full = os.path.abspath(text).encode("utf-8", "surrogateescape")
    except OSError:  # the working directory is gone: the path as given
        full = text.encode("utf-8", "surrogateescape")
    if len(full) > PATH_MAX_BYTES:
        raise argparse.ArgumentTypeError(f"the path {text[:30]}... is {len(full):,} bytes as an absolute path; "
                                         f"paths may have at most {PATH_MAX_BYTES:,}; choose a shorter path")
    for part in text.split(os.sep):
        n = len(part.encode("utf-8", "surrogateescape"))
        if n > NAME_MAX_BYTES:
            raise argparse.ArgumentTypeError(f"the name {part[:20]}... in the path is {n} bytes; file names may "
                                             f"have at most {NAME_MAX_BYTES}; choose a shorter name")
    return text


path.bounds = None


def scheduler(text: str) -> str:
    """An argparse ``type`` for ``--scheduler``: an address this tool can connect to
    (:func:`fin_designer.optimize.executors.check_scheduler_address`: tcp://HOST:PORT)."""
    from fin_designer.optimize.executors import check_scheduler_address

    try:
        return check_scheduler_address(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--scheduler ")) from None


def _jsonable(obj: Any):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if hasattr(obj, "__fspath__"):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


#: Display-unit key suffixes and their SI replacement and factor: ``--json`` is SI with the unit in
#: every key, so a number a library reports in a display unit (``volume_mm3``, ``t_inner_mm``) is
#: converted on the way out (units and factors from fin_designer.quantities.UNITS). Longest suffix first.
SI_SUFFIXES = tuple((f"_{u}", f"_{UNITS[u].si}", UNITS[u].to_si) for u in (
    "cm_s", "mm3", "mm2", "mm", "um", "cm", "GPa", "MPa", "mW", "mN", "deg", "g", "pct", "percent"))


def _numeric(value) -> bool:
    if isinstance(value, bool):
        return False
    if value is None or isinstance(value, (int, float)):
        return True
    if isinstance(value, (list, tuple)):
        return all(_numeric(v) for v in value)
    if isinstance(value, dict):  # e.g. volumes_mm3: {material: volume}
        return all(_numeric(v) and not isinstance(v, dict) for v in value.values())
    return False


def _scaled(value, factor):
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        return [_scaled(v, factor) for v in value]
    if isinstance(value, dict):
        return {k: _scaled(v, factor) for k, v in value.items()}
    return value * factor


def _si_dict(items) -> dict:
    """``items`` as a dict in SI: a display-unit suffix (SI_SUFFIXES) on a key holding numbers is
    replaced and the numbers scaled; other keys are kept."""
    out = {}
    for k, v in items:
        key, value = k, v
        for suffix, si, factor in SI_SUFFIXES:
            if k.endswith(suffix) and len(k) > len(suffix) and _numeric(v):
                key, value = k[: -len(suffix)] + si, _scaled(v, factor)
                break
        if key in out:
            raise ValueError(f"--json: {k!r} and another key both become {key!r} in SI")
        out[key] = value
    return out


def print_json(data: Any) -> None:
    """Print one JSON object on stdout (NaN/inf are written as null, so the output is strict JSON),
    in SI with the unit in every key (:func:`_si_dict`)."""

    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return _si_dict((k, clean(v)) for k, v in o.items())
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o

    sys.stdout.write(json.dumps(clean(json.loads(json.dumps(data, default=_jsonable))), indent=2) + "\n")


def table(rows: list[dict[str, Any]], columns: list[tuple[str, str, str]]) -> str:
    """A plain-text table: ``columns`` are (key, header, format spec)."""
    cells = [[h for _, h, _ in columns]]
    for r in rows:
        cells.append([("-" if r.get(k) is None else format(r[k], f)) for k, _, f in columns])
    widths = [max(len(c[i]) for c in cells) for i in range(len(columns))]
    # numbers right-aligned, text (format "s") left-aligned, as people read tables
    just = [str.ljust if f == "s" else str.rjust for _, _, f in columns]
    lines = ["  ".join(just[i](c[i], widths[i]) for i in range(len(columns))).rstrip() for c in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def add_force(p: argparse.ArgumentParser) -> None:
    """``--force``: the one way to replace an output fin-designer did not write (docs/robustness.md)."""
    p.add_argument("--force", action="store_true",
                   help="replace an existing output file or directory that fin-designer did not write "
                        "(an input of the command is never replaced)")


def add_json(p: argparse.ArgumentParser, text: str) -> None:
    """``--json`` (``text`` its help), then ``--force`` (:func:`add_force`)."""
    p.add_argument("--json", action="store_true", help=text)
    add_force(p)


def add_robot(p, what: str = "robot profile TOML") -> None:
    p.add_argument("--robot", type=path, metavar="FILE", help=f"{what} (default profiles/robot-14cm.toml)")


def add_robot_and_mount(p: argparse.ArgumentParser, no_mount_help: str) -> None:
    """``--robot FILE`` and either ``--mount FILE`` or ``--no-mount``."""
    add_robot(p)
    m = p.add_mutually_exclusive_group()
    m.add_argument("--mount", type=path, metavar="FILE", help="mount-tab profile TOML (default profiles/mount-servo-horn.toml)")
    m.add_argument("--no-mount", action="store_true", help=no_mount_help)


def add_calibration(p, text: str, no_text: str) -> None:
    """Either ``--calibration FILE`` or ``--no-calibration``: ``args.calibration`` is the file,
    ``None`` (the command's default calibration) or ``False`` (none)."""
    cal = p.add_mutually_exclusive_group()
    cal.add_argument("--calibration", type=path, metavar="FILE", help=text)
    cal.add_argument("--no-calibration", dest="calibration", action="store_const", const=False, help=no_text)


def add_solutions(p, what: str = "solutions file") -> None:
    """``--solutions FILE`` (``what`` its help): where fin names are looked up (solutions.resolve_solutions)."""
    p.add_argument("--solutions", type=path, metavar="FILE",
                   help=f"{what} (default: the one `select` or `pipeline` wrote last in this project, "
                        "else studies/paper/solutions.toml; the first line of output names it)")


def add_executor(p) -> None:
    """Either ``--workers N`` or ``--scheduler tcp://HOST:PORT``: where a study's swims run."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count(MAX_WORKERS), metavar="N",
                       help="local worker processes (default: CPU count; 1 = in-process)")
    where.add_argument("--scheduler", type=scheduler, metavar="tcp://HOST:PORT",
                       help="evaluate on this Dask distributed scheduler")


def add_min_speed(p, default_cm_s: float, text: str) -> None:
    """``--min-speed CM_S``, given in cm/s: ``args.min_speed`` is in m/s."""
    from fin_designer.simulate.evaluate import metric_si

    cm_s = number("nonnegative", at_most=10_000.0, unit="cm/s")

    def parse(value: str) -> float:
        return metric_si("speed_m_s", cm_s(value))

    parse.bounds = cm_s.bounds
    p.add_argument("--min-speed", type=parse, default=metric_si("speed_m_s", default_cm_s), metavar="CM_S", help=text)


#: gene -> (its flag, what it is, the sign it may take): the flags that give a design gene by gene
#: (simulate, export); the unit, the conversion to SI and the genome's range in the help come from
#: fin_designer.design (DISPLAY_UNITS, gene_range_text)
GENE_FLAGS = {
    "amplitude_rad": ("--amplitude", "servo amplitude A", "any"),
    "frequency_Hz": ("--frequency", "servo frequency F", "positive"),
    "length_m": ("--length", "fin length L", "positive"),
    "height_m": ("--height", "fin height d", "positive"),
    "modulus_Pa": ("--modulus", "fin Young's modulus E", "positive"),
    "damping_ratio": ("--damping", "joint damping ratio zeta, fraction of critical", "nonnegative"),
}


def add_gene_flags(group, genes=tuple(GENE_FLAGS), note=lambda gene: "", signed: bool = True) -> None:
    """One flag per gene of ``genes`` (:data:`GENE_FLAGS`), in its display unit; ``note(gene)`` ends
    its help; ``signed=False`` refuses a negative amplitude too."""
    from fin_designer.design import DISPLAY_UNITS, gene_range_text

    for gene in genes:
        flag, what, kind = GENE_FLAGS[gene]
        u = DISPLAY_UNITS[gene]
        group.add_argument(flag, type=number(kind if signed or kind != "any" else "positive",
                                             at_most=GENE_AT_MOST[flag[2:]]),
                           metavar=(u.unit or "RATIO").upper(),
                           help=f"{what}{', ' + u.unit if u.unit else ''} (genome {gene_range_text(gene)}{note(gene)})")


def gene_value(args, gene: str):
    """The value given to ``gene``'s flag (:data:`GENE_FLAGS`, display unit), or None."""
    return getattr(args, GENE_FLAGS[gene][0][2:])


def segment_values(args, dest: str, gene: str, n_segments: int | None = None):
    """The values of per-segment flag ``dest`` (e.g. ``segment_height``, display units) or None,
    checked: ``n_segments`` of them when given, the first agreeing with ``gene``'s single flag,
    which is filled from the list when it was left out."""
    values, flag, single = getattr(args, dest, None), "--" + dest.replace("_", "-"), GENE_FLAGS[gene][0]
    if values is None:
        return None
    if n_segments is not None and len(values) != n_segments:
        raise InputError(f"{flag} has {len(values)} values; the robot has {n_segments} segments "
                         "(one value per segment, root first)")
    if gene_value(args, gene) is None:
        setattr(args, single[2:], values[0])
    elif gene_value(args, gene) != values[0]:
        raise InputError(f"{single} {gene_value(args, gene):g} and {flag}'s first value {values[0]:g} "
                         f"disagree; segment 1 is {flag}'s first value (leave {single} out or make them equal)")
    return values


def again_lines(solutions, first: str, export: str = "") -> list[str]:
    """The commands that simulate and export fin ``first`` of the solutions file just written
    (``export``: more export flags, e.g. its calibration)."""
    from fin_designer.paths import shown

    sols = shown(solutions)
    return [f"fin-designer simulate --solution {first} --solutions {sols}",
            f"fin-designer export --solution {first} --solutions {sols}{export}"]


def invoked_command(name: str) -> str:
    """The command line as the user typed it from ``name`` on (``fin-designer NAME ...``), shell-quoted,
    for provenance in a written file; ``fin-designer NAME`` when called from Python."""
    import shlex

    argv = sys.argv[1:]
    if name not in argv:
        return f"fin-designer {name}"
    return "fin-designer " + " ".join(shlex.quote(a) for a in argv[argv.index(name):])
