"""The named-solutions file: designs picked from a front (Fin1..Fin4), read back by name.

Written by ``fin-designer select`` (and ``pipeline``); read by ``simulate --solution``,
``export --solution`` and ``validate``. Which file they read (:func:`resolve_solutions`): the one
given with ``--solutions FILE``; else the one ``select`` or ``pipeline`` wrote last in this
project (recorded in ``runs/latest-solutions.txt``); else the shipped
``studies/paper/solutions.toml``. Each of them names the file, and why, in its first line.
TOML, SI units in every key::

    schema = "fin-designer/solutions@1"
    source = "studies/paper"           # where the designs came from
    [[solutions]]
    name = "Fin1"
    amplitude_rad = 0.36
    ...                                 # the six genes of fin_designer.design.GENE_NAMES
    [solutions.predicted]              # what the simulator predicts for the printed part
    speed_m_s = 0.05
    efficiency = 0.38
    power_W = 0.001
    [solutions.part]                   # the printed part (optional): its core
    core_layers = 16                    # the genes' modulus and damping are this core's calibrated E, zeta
    designed_modulus_Pa = 1.3e8         # only when the study's design gene differed from the printed core
    segment_core_layers = [16, 14, 12, 12, 10]  # a graded fin: each segment's core, root first

A graded fin (docs/model.md "Graded fins") adds, beside the six genes, the moduli and damping
ratios of segments 2..N (``modulus_2_Pa .. modulus_N_Pa, damping_ratio_2 .. damping_ratio_N``), a
planform fin the heights ``height_2_m .. height_N_m`` (:attr:`fin_designer.genome.Layout.extra_names`):
all of them or none.
    [solutions.robustness]             # optional: the fin over its tolerance samples (fin_designer/robustness.py)
    samples = 100
    invalid_fraction = 0.0
    speed_m_s_p10 = 0.048
    ...
"""

from __future__ import annotations

import os
import sqlite3
import stat
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from fin_designer import paths
from fin_designer.design import DISPLAY_UNITS, GENE_NAMES, GENE_UPPER, FinDesign
from fin_designer.errors import DataFileError, FinDesignerError, InputError, NotFoundError, StudyError, warn_stale
from fin_designer.fileio import atomic_write_text, file_kind, io_error, read_text, read_toml, write_toml
from fin_designer.genome import FAMILIES, MAX_SEGMENTS, Layout, gene_index
from fin_designer.optimize.store import StudyStore, db_path
from fin_designer.ownership import Kind, check_name_length, schema_key
from fin_designer.schema import Section, count, load, quantity

SCHEMA = "fin-designer/solutions@1"
#: The output kind of a solutions file (fin_designer/ownership.py): its schema key.
SOLUTIONS = Kind("solutions", "a solutions file", schema_key("fin-designer/solutions@"))


#: The least speed of a named fin by default, m/s, shared by ``select`` and ``pipeline``: below
#: about 2 cm/s the fish is still accelerating at the end of the 10 s swim (docs/study.md).
DEFAULT_MIN_SPEED_M_S = 0.02
#: Default least part distance between two named fins (10 % in length, height or modulus).
DEFAULT_SEPARATION = 0.10
#: Default largest distance from the front of a fin taken from near it (5 % in each objective).
DEFAULT_TOLERANCE = 0.05

class Part(Section):
    """The printed part of a named fin, ``[solutions.part]`` (a printable-cores study, or select's
    printed parts): its core, and what the design asked for where the print differs. Every key
    may be absent (``None``); ``Part()`` is a fin with no part named."""

    core_layers: count(ge=1, le=10000) | None = None
    segment_core_layers: list[count(ge=1, le=10000)] | None = None  #: a graded fin's cores, root first
    designed_modulus_Pa: quantity("Pa", ge=1e3, le=1e12) | None = None
    designed_damping_ratio: quantity("", ge=1e-6, le=10.0) | None = None

    def as_dict(self) -> dict:
        """The keys that are set, in file order (the solutions file's table, select's JSON)."""
        return {k: v for k, v in msgspec.structs.asdict(self).items() if v is not None}

    @property
    def names_core(self) -> bool:
        """True when the part names its core(s): its genes are the printed part's."""
        return self.core_layers is not None or self.segment_core_layers is not None


@dataclass(frozen=True)
class NamedSolution:
    """A design with a name and what the simulator predicted for it (SI)."""

    name: str
    design: FinDesign
    predicted: dict[str, float] = field(default_factory=dict)
    robustness: dict[str, float] = field(default_factory=dict)
    part: Part = field(default_factory=Part)  #: the printed part: its core and what the design asked for

    def __post_init__(self):
        if not self.name or not self.name.replace("-", "").replace("_", "").isalnum():
            raise InputError(f"solution name {self.name!r} is not a name; use letters, digits, '-' or '_'")


@dataclass(frozen=True)
class SolutionSet:
    """All the named solutions of one file, in file order."""

    solutions: tuple[NamedSolution, ...]
    source: str = ""
    path: Path | None = None
    why: str = ""  # how the file was chosen (resolve_solutions), for the reader's first line

    def banner(self) -> str:
        """The first line of output of a command that read this file: which file, and why."""
        where = "(in memory)" if self.path is None else paths.shown(self.path)
        return f"solutions: {where}" + (f" ({self.why})" if self.why else "")

    def names(self) -> list[str]:
        return [s.name for s in self.solutions]

    def get(self, name: str) -> NamedSolution:
        for s in self.solutions:
            if s.name.lower() == name.lower():
                return s
        where = f" in {self.path}" if self.path else ""
        raise NotFoundError(f"no solution named {name!r}{where}; known: {', '.join(self.names()) or 'none'}")


def check_latest_record() -> Path:
    """Check, before a command writes anything, that the record of the latest solutions file
    (``$FIN_DESIGNER_LATEST_SOLUTIONS``) can be written: a bad path is one line now, not a
    traceback after ``solutions.toml`` was already written."""
    record = paths.latest_solutions_record()
    fix = "set FIN_DESIGNER_LATEST_SOLUTIONS to a file in a writable directory, or unset it"
    try:
        check_name_length(record, "FIN_DESIGNER_LATEST_SOLUTIONS")
    except FinDesignerError as exc:
        raise InputError(f"{exc}; {fix}") from None
    if len(os.fsencode(os.path.abspath(record))) > 4095:
        raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS is a path over 4,095 bytes; {fix}")
    try:
        if record.exists() or record.is_symlink():
            mode = os.stat(record).st_mode
            if not stat.S_ISREG(mode):
                raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS={record} is {file_kind(mode)}, not a file; {fix}")
            if not os.access(record, os.W_OK):
                raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS={record} is not writable; {fix}")
        parent = record.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS={record}: {parent} is a file, not a directory; {fix}")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS={record}: {parent} is not writable; {fix}")
    except OSError as exc:
        raise InputError(f"FIN_DESIGNER_LATEST_SOLUTIONS={record}: {exc.strerror or exc}; {fix}") from None
    return record


def record_latest(path: str | Path, command: str) -> None:
    """Record ``path`` as the solutions file this project's ``command`` (select, pipeline) wrote
    last; :func:`resolve_solutions` reads it back. The record names the file relative to itself."""
    record = check_latest_record()
    try:
        record.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise io_error(record.parent, exc, "create directory") from None
    rel = Path(os.path.relpath(Path(path).resolve(), record.parent.resolve())).as_posix()
    atomic_write_text(record, f"{rel}\t{command}\n")


def resolve_solutions(path: str | Path | None = None) -> tuple[Path, str]:
    """(the solutions file to read, why it was chosen) by the one default rule:
    an explicit ``path`` (``--solutions FILE``); else the file ``select`` or ``pipeline`` wrote
    last in this project (:func:`record_latest`), while it exists; else the shipped
    ``studies/paper/solutions.toml``."""
    if path is not None:
        return Path(path), "given by --solutions"
    shipped = paths.default_solutions_path()
    record = paths.latest_solutions_record()
    gone = ""
    try:
        text = read_text(record, "record of the latest solutions file").strip() if record.exists() else ""
    except DataFileError:  # a FIFO, a directory, unreadable: no record
        text = ""
    if text:
        rel, _, command = text.partition("\t")
        latest = Path(os.path.normpath(record.parent / rel))
        if latest.is_file():
            return latest, (f"the latest written by `fin-designer {command or 'select'}`; "
                            "--solutions FILE for another")
        gone = f"; the latest written, {rel}, is gone"
    return shipped, f"the shipped paper study's fins{gone or ': no select or pipeline has written one here'}; " \
                    "--solutions FILE for another"


def _gene(i: int):
    """A gene as a solutions file holds it: SI, from 0 to ten times the genome's upper bound (a
    design off the genome is warned about where it is used, not refused here)."""
    return quantity(DISPLAY_UNITS[GENE_NAMES[i]].unit and "SI", ge=0.0, le=10.0 * float(GENE_UPPER[i]))


#: The per-segment genes a solutions file may carry (segments 2..MAX_SEGMENTS, a robot's limit), SI.
_SEGMENT_KEYS = Layout(MAX_SEGMENTS, FAMILIES).extra_names


#: One ``[[solutions]]`` entry (:mod:`fin_designer.schema`): its name, the six genes, and the open
#: table of what was predicted (metric name -> SI number; metrics may be added freely). A new
#: per-fin table is one more field here (as ``part``, a :class:`Part`).
SolutionEntry = msgspec.defstruct(
    "SolutionEntry", [("name", str), *[(g, _gene(i)) for i, g in enumerate(GENE_NAMES)],
                      *[(k, _gene(gene_index(Layout(1, FAMILIES).base_of(k))) | None, None) for k in _SEGMENT_KEYS],
                      ("predicted", dict[str, float], {}), ("part", Part | None, None),
                      ("robustness", dict[str, float], {})], bases=(Section,), kw_only=True)


class SolutionsFile(Section, kw_only=True):
    """The solutions file's format."""

    schema: str
    source: str = ""
    solutions: list[SolutionEntry] = []


def load_solutions(path: str | Path | None = None) -> SolutionSet:
    """Read a solutions file; ``None`` follows :func:`resolve_solutions` (the latest written by
    select/pipeline, else the shipped ``studies/paper/solutions.toml``)."""
    path, why = resolve_solutions(path)
    data = read_toml(path, "solutions file")
    if data.get("schema") != SCHEMA:
        raise DataFileError(path, f"schema is {data.get('schema')!r}, not {SCHEMA!r}; write it with `fin-designer select`")
    parsed = load(path, data, SolutionsFile, "write it with `fin-designer select`")
    if not parsed.solutions:
        raise DataFileError(path, "no [[solutions]] entries; run `fin-designer select` to write some")
    out = []
    seen = set()
    for i, row in enumerate(parsed.solutions, 1):
        try:
            # the six genes and, for a graded or planform fin, each family's segments 2..N, all of them
            # or none (Layout.of_names, one line naming the rest)
            values = {k: v for k in (*GENE_NAMES, *_SEGMENT_KEYS) if (v := getattr(row, k)) is not None}
            Layout.of_names(values, "give every segment's value of the fin's per-segment genes, or none of them")
            design = FinDesign.from_dict(values)
            part = Part() if row.part is None else row.part
            _check_part(design, part)
            rob = {k: (int(v) if k in ("samples", "seed") else float(v)) for k, v in row.robustness.items()}
            sol = NamedSolution(row.name, design, dict(row.predicted), part=part, robustness=rob)
        except (InputError, TypeError, ValueError) as exc:
            raise DataFileError(path, f"solution #{i}: {exc}") from None
        if sol.name.lower() in seen:
            raise DataFileError(path, f"solution name {sol.name!r} appears twice; rename one (names are unique, case aside)")
        seen.add(sol.name.lower())
        out.append(sol)
    result = SolutionSet(tuple(out), str(data.get("source", "")), path, why)
    check_against_study(result)
    return result


def _check_part(design: FinDesign, part: Part) -> None:
    """``segment_core_layers``: one whole layer count per segment of a graded fin, the first one
    ``core_layers`` when both are given."""
    cores = part.segment_core_layers
    if cores is None:
        return
    n = design.layout.n_segments
    if n == 1:
        raise InputError("[solutions.part] segment_core_layers is for a graded fin; this fin has no modulus_2_Pa.. "
                         "(did you mean core_layers?)")
    if len(cores) != n:
        raise InputError(f"[solutions.part] segment_core_layers has {len(cores)} entries; the fin has {n} segments")
    if part.core_layers is not None and part.core_layers != cores[0]:
        raise InputError(f"[solutions.part] core_layers {part.core_layers} must be segment 1's core, "
                         f"segment_core_layers[0] = {cores[0]}")


def study_of(solutions: SolutionSet) -> Path | None:
    """The study directory a solutions file's ``source`` names, when it holds a study store: relative
    to the project root (as select writes a study inside it), else to the solutions file's directory."""
    for study in _sources(solutions):
        try:
            if db_path(study).is_file():
                return study
        except OSError:
            continue
    return None


def _sources(solutions: SolutionSet) -> list[Path]:
    """Where a solutions file's ``source`` may be: itself when absolute, else relative to the
    project root (as select writes a study inside it), then to the file's directory (none without one)."""
    if not solutions.source:
        return []
    src = Path(solutions.source)
    return [src] if src.is_absolute() else [paths.project_root() / src, Path(solutions.path).parent / src]


def study_genes(sol) -> dict[str, float]:
    """Every gene of a named fin as its study stores it, by the store's column names: the six of
    :data:`GENE_NAMES` and, for a graded fin, ``modulus_i_Pa`` and ``damping_ratio_i`` of segments
    2..N; the study's design genes where the printed part differs (``[solutions.part] designed_*``)."""
    asked = sol.part.as_dict()
    return {g: float(asked.get(f"designed_{g}", v)) for g, v in sol.design.as_dict().items()}


def belongs_to(solutions: SolutionSet, study_dir) -> bool:
    """True when ``solutions`` names fins of ``study_dir``: its ``source`` is that study (or it
    records none, as hand-written files may). A solutions file copied into another study's folder
    is not that study's fins."""
    if not solutions.source:
        return True
    try:
        return any(study.resolve() == Path(study_dir).resolve() for study in _sources(solutions))
    except OSError:
        return False


def solutions_of_study(study_dir, what: str = "its named fins"):
    """``STUDY/solutions.toml`` when it names fins of ``STUDY``, else ``None``: a file whose
    ``source`` is another study is left out with one warning line (the report and Figs. 7-10
    never show another study's fins as this one's)."""
    path = Path(study_dir) / "solutions.toml"
    if not path.is_file():
        return None
    sols = load_solutions(path)
    if not belongs_to(sols, study_dir):
        warn_stale(f"{paths.shown(path)} names fins of the study {sols.source}, not of {paths.shown(study_dir)}; "
                   f"they are left out of {what}: re-run `fin-designer select {paths.shown(study_dir)}`, or pass "
                   "--solutions FILE to show them on purpose")
        return None
    return sols


def check_against_study(solutions: SolutionSet) -> list[str]:
    """Warn (:class:`~fin_designer.errors.StaleSourceWarning`, one line) when a named fin is not a
    design of the study its file names: no row of the study's individuals table has its genes (the
    study's design genes: ``[solutions.part] designed_*`` where the printed part differs). A warning,
    not a refusal: the fin's genes are in the file and still mean what they say, but the study was
    re-run or the file edited. A study without a store (the shipped one, or moved) is not checked.
    Returns the names of the fins not found."""
    study = study_of(solutions)
    if study is None:
        return []
    try:
        store = StudyStore.open(study)
    except StudyError as exc:
        warn_stale(f"{paths.shown(solutions.path)}: its fins cannot be checked against their study "
                   f"{solutions.source} ({exc})")
        return []
    missing = []
    try:
        stored = list(store.layout().names)
        for sol in solutions.solutions:
            genes = study_genes(sol)  # every gene: a graded fin's segments 2..N too
            if list(genes) != stored:
                missing.append(sol.name)  # a graded fin of a uniform study, or the other way round
                continue
            where = " AND ".join(f"abs({g} - ?) <= ?" for g in genes)
            params = [x for v in genes.values() for x in (v, 1e-9 * abs(v))]
            if store.conn.execute(f"SELECT 1 FROM individuals WHERE {where} LIMIT 1", params).fetchone() is None:
                missing.append(sol.name)
    except sqlite3.Error as exc:
        warn_stale(f"{paths.shown(solutions.path)}: its fins cannot be checked against their study "
                   f"{solutions.source} ({exc})")
        return []
    finally:
        store.close()
    if missing:
        warn_stale(f"{paths.shown(solutions.path)}: {', '.join(missing)} {'is' if len(missing) == 1 else 'are'} "
                   f"not a design of its study {paths.shown(db_path(study))} (the study was re-run or the file "
                   f"edited); re-run `fin-designer select {paths.shown(study)}` to name fins of this study")
    return missing


def save_solutions(path: str | Path, solutions: SolutionSet | list[NamedSolution], *, source: str = "",
                   header: str = "fin-designer named solutions (SI units).") -> Path:
    """Write a solutions file atomically."""
    items = solutions.solutions if isinstance(solutions, SolutionSet) else tuple(solutions)
    if isinstance(solutions, SolutionSet) and not source:
        source = solutions.source
    rows = []
    for s in items:
        row = {"name": s.name, **s.design.as_dict()}
        if s.predicted:
            row["predicted"] = dict(s.predicted)
        if s.part.as_dict():
            row["part"] = s.part.as_dict()
        if s.robustness:
            row["robustness"] = dict(s.robustness)
        rows.append(row)
    return write_toml(path, {"schema": SCHEMA, "source": source, "solutions": rows}, header=header)
