"""Study settings, and moving NSGA-II state between pymoo populations and the store."""

from __future__ import annotations

import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from fin_designer.design import gene_index
from fin_designer.errors import DataFileError, StudyError
from fin_designer.evaluation import DEFAULT_EVALUATOR, FIELDS, Evaluation, evaluator_path, resolve
from fin_designer.fileio import first_difference
from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD
from fin_designer.optimize.operators import operator_settings
from fin_designer.optimize.pymoo_adapter import hypervolume_indicator, new_population, set_evaluated
from fin_designer.optimize.problem import DEFAULT_OBJECTIVES, ProblemSpec, integral, objectives_of, with_core_rows
from fin_designer.optimize.store import StudyStore, damaged_advice, db_path, utc_now
from fin_designer.robot import RobotProfile, load_robot
from fin_designer.robustness import Tolerances, tolerances_for
from fin_designer.schema import Model, count, load
from fin_designer.stiffness import KINDS, PLANFORMS, segments_of_kind


#: Upper bounds of the settings that set a study's cost (the paper: 200 x 500 x 20). Above them a
#: typo (a population of 1099511627776 asked 48 TiB) is refused before anything is allocated.
MAX_SCALE = {"population": 100_000, "generations": 1_000_000, "replicates": 1_000}
#: At most this many designs evaluated per generation (population x replicates).
MAX_DESIGNS_PER_GENERATION = 1_000_000


def check_scale(population=None, generations=None, replicates=None) -> None:
    """Refuse a study scale beyond :data:`MAX_SCALE` (one line, before anything is written)."""
    given = {"population": population, "generations": generations, "replicates": replicates}
    for name, value in given.items():
        if value is not None and not isinstance(value, bool) and isinstance(value, int) and value > MAX_SCALE[name]:
            raise StudyError(f"{name} {value} is more than the {MAX_SCALE[name]:,} a study may have; "
                             f"give a smaller --{name}")
    if population is not None and replicates is not None and population * replicates > MAX_DESIGNS_PER_GENERATION:
        raise StudyError(f"population x replicates = {population * replicates:,} designs per generation is more than "
                         f"{MAX_DESIGNS_PER_GENERATION:,}; give a smaller --population or --replicates")


class StudySettings(Model, frozen=True, kw_only=False):
    """Everything that determines a study's results (not where it runs): the runtime model and
    ``settings`` in a study's meta table at once (:mod:`fin_designer.schema`); its ranges are the
    ones a study may be started with. A library caller's 8.0 or numpy integer is the whole number it is."""

    __owner__ = "study"
    __error__ = StudyError

    population: count(ge=2, le=MAX_SCALE["population"], example=200)
    generations: count(ge=0, le=MAX_SCALE["generations"], example=500)
    replicates: count(ge=1, le=MAX_SCALE["replicates"], example=20)
    seed: count(ge=0, le=2**63 - 1)
    evaluator: str  #: ``module:function`` path
    problem: ProblemSpec

    def __post_init__(self):
        for name in ("population", "generations", "replicates", "seed"):
            msgspec.structs.force_setattr(self, name, integral(getattr(self, name)))
        super().__post_init__()

    def check(self):
        check_scale(self.population, self.generations, self.replicates)

    def as_dict(self) -> dict:
        return {**{k: getattr(self, k) for k in self.__struct_fields__}, "problem": self.problem.as_dict()}

    @classmethod
    def from_dict(cls, d: dict, where: str = "the study settings") -> StudySettings:
        """Inverse of :meth:`as_dict`: an unknown key, a wrong type or a number outside its range is
        one :class:`~fin_designer.errors.DataFileError` on ``where`` (:func:`read_settings` turns it
        into the store's one-line damage report)."""
        return load(where, {**d, "problem": with_core_rows(d.get("problem"))} if isinstance(d, dict) else d, cls)


def read_settings(store: StudyStore, study_dir) -> StudySettings:
    """A store's study settings; damaged or foreign ones are one :class:`StudyError` naming the
    file, what is wrong, and how to recover (never "resume", which is what failed)."""
    try:  # StudyStore.meta has refused a store without its settings
        return StudySettings.from_dict(store.meta()["settings"], where=f"{store.path}: the study settings")
    except DataFileError as exc:  # the schema layer's line names the file and the key already
        raise StudyError(f"{exc}; {damaged_advice(study_dir)}") from None


@dataclass(frozen=True)
class StudyRequest:
    """What a run asks of its study, declared once: :func:`fin_designer.optimize.runner.run_study`
    takes these as keywords.

    Settings left ``None`` take the stored value on resume, else the defaults (the paper's scale
    :data:`~fin_designer.optimize.scale.PAPER_SCALE`, a fresh random seed that is recorded, the
    shipped robot, its ``max_power_W``, Table I bounds, ``fin_designer.simulate:swim_batch``,
    objectives :data:`~fin_designer.optimize.problem.DEFAULT_OBJECTIVES`, speed and efficiency).
    On resume, ``generations`` may grow; any other differing setting is an error (:func:`_check_resume`).
    ``evaluate``: an evaluator or its ``module:function`` path (held as the path).
    ``cores``: (layers, modulus_Pa, damping_ratio or None) of every printable core
    (:func:`fin_designer.optimize.damping.study_cores`): the stiffness variable is then the core
    (:mod:`fin_designer.stiffness`); without it E is continuous.
    ``damping_table`` (studies before the printable cores): (modulus_Pa, damping_ratio) of every printable core (a damping calibration):
    each design's damping then follows from its modulus (:meth:`fin_designer.stiffness.ContinuousModulus.to_genes`);
    ``damping_bounds``: the damping gene's range when it is searched. ``max_speed_change``: the
    settled-swim constraint's limit on |window speed change| (``None``: not constrained).
    ``joint_margin_rad``: the margin from the fold cliff, the largest joint angle a design may reach
    (default :data:`~fin_designer.optimize.margin.DEFAULT_JOINT_MARGIN_RAD`; ``None``: none); it applies
    to a new study, a resumed one keeps what it was made with.
    ``robust_samples`` K > 0: optimise robust statistics over K samples of ``robust_tolerances`` (a
    :class:`fin_designer.robustness.Tolerances`, default those of the robot, its printer and no
    calibration; held as plain numbers) (:mod:`fin_designer.optimize.robust`); a new study only.
    ``stiffness``: ``"uniform"`` (the paper's one core, the default of a new study) or ``"graded"``
    (root and tip cores, one core per segment between them; needs ``cores``); ``None`` keeps a
    resumed study's.
    ``planform``: ``"rectangle"`` (the default of a new study) or ``"taper"`` (a root and a tip height,
    :class:`fin_designer.stiffness.TaperedPlanform`, with any stiffness); ``None`` keeps a resumed study's."""

    population: int | None = None
    generations: int | None = None
    replicates: int | None = None
    seed: int | None = None
    evaluate: Any = None
    robot: RobotProfile | None = None
    max_power_W: float | None = None
    power_constraint: bool = True
    modulus_bounds_Pa: tuple[float, float] | None = None
    objectives: tuple[str, ...] | None = None
    damping_table: Any = None
    cores: tuple | None = None
    damping_bounds: tuple[float, float] | None = None
    max_speed_change: float | None = None
    joint_margin_rad: float | None = DEFAULT_JOINT_MARGIN_RAD
    robust_samples: int = 0
    robust_tolerances: Any = None
    stiffness: str | None = None  #: a :data:`fin_designer.stiffness.KINDS` kind
    planform: str | None = None  #: a :data:`fin_designer.stiffness.PLANFORMS` kind

    def __post_init__(self):
        if self.evaluate is not None:
            object.__setattr__(self, "evaluate", evaluator_path(self.evaluate))
        if self.cores is not None:
            object.__setattr__(self, "cores", tuple(map(tuple, self.cores)))
        tolerances = self.robust_tolerances
        if self.robust_samples and tolerances is None:
            tolerances = tolerances_for(self.robot if self.robot is not None else load_robot())
        object.__setattr__(self, "robust_tolerances", None if not self.robust_samples else
                           tolerances.as_dict() if isinstance(tolerances, Tolerances) else dict(tolerances))
        for name, kinds in (("stiffness", KINDS), ("planform", PLANFORMS)):
            if getattr(self, name) not in (None, *kinds):
                raise StudyError(f"unknown {name} {getattr(self, name)!r}; use {' or '.join(map(repr, kinds))}")


def _new_settings(req: StudyRequest, defaults: dict, robot: RobotProfile) -> StudySettings:
    limit = (req.max_power_W if req.max_power_W is not None else robot.max_power_W) if req.power_constraint else None
    spec = ProblemSpec.for_robot(robot, req.modulus_bounds_Pa, max_power_W=limit,
                                 objectives=req.objectives or DEFAULT_OBJECTIVES,
                                 damping_table=req.damping_table, damping_bounds=req.damping_bounds,
                                 max_speed_change=req.max_speed_change, cores=req.cores,
                                 max_joint_angle_rad=req.joint_margin_rad,
                                 robust_samples=req.robust_samples or 0,
                                 robust_tolerances=req.robust_tolerances,
                                 graded_segments=segments_of_kind(req.stiffness, robot.n_segments),
                                 planform_segments=segments_of_kind(req.planform, robot.n_segments))
    seed = req.seed if req.seed is not None else int(np.random.SeedSequence().entropy % 2**32)
    scale = [getattr(req, k) if getattr(req, k) is not None else defaults[k] for k in ("population", "generations",
                                                                                        "replicates")]
    check_scale(*scale)  # worded with the flag to change, before the schema's range check
    return StudySettings(*scale, seed, req.evaluate or DEFAULT_EVALUATOR, spec)


def open_or_create(out_dir: Path, req: StudyRequest, resume: bool, defaults: dict):
    """Open the study in ``out_dir`` for resuming, or create it: -> (store, settings, robot, last gen)."""
    if db_path(out_dir).exists():
        if not resume:
            raise StudyError(f"{out_dir} already holds a study; pass --resume to continue it, or choose another --out")
        store = StudyStore.open(out_dir, writable=True)
        try:
            meta = store.meta()
            settings = _check_resume(out_dir, read_settings(store, out_dir), meta["robot"], req)
            robot = RobotProfile(**meta["robot"])
            store.set_meta("settings", settings.as_dict())
            return store, settings, robot, store.last_generation()
        except BaseException:
            store.close()
            raise
    import pymoo

    from fin_designer import __version__

    robot = req.robot if req.robot is not None else load_robot()
    settings = _new_settings(req, defaults, robot)
    resolve(settings.evaluator)  # fail before creating anything
    versions = {"fin_designer": __version__, "pymoo": pymoo.__version__, "numpy": np.__version__,
                "python": platform.python_version()}
    store = StudyStore.create(out_dir, {"settings": settings.as_dict(), "robot": robot.as_dict(),
                                        "operators": operator_settings(), "versions": versions,
                                        "created_utc": utc_now()})
    return store, settings, robot, -1


def _check_resume(out_dir, stored: StudySettings, stored_robot: dict, req: StudyRequest) -> StudySettings:
    def differs(name, old, new):
        raise StudyError(f"{out_dir} was created with {name} = {old}, not {new}; drop the flag to resume it, "
                         "or start a new study with another --out")

    for name, asked in (("population", req.population), ("replicates", req.replicates), ("seed", req.seed),
                        ("evaluator", req.evaluate)):
        if asked is not None and asked != getattr(stored, name):
            differs(name, getattr(stored, name), asked)
    if req.generations is not None and req.generations < stored.generations:
        differs("generations", stored.generations, f"{req.generations} (a study can only be extended)")
    # Compared as profiles, so a study stored before a profile gained keys (with their defaults) resumes;
    # tolerance fields are left out: they never enter a study's results (a robust study stores its own)
    from fin_designer.robot import swim_fields

    if req.robot is not None and swim_fields(req.robot) != swim_fields(RobotProfile(**stored_robot)):
        differs("robot", stored_robot.get("name"), f"a different profile ({req.robot.name})")
    p = stored.problem
    if not req.power_constraint and p.max_power_W is not None:
        differs("max power", f"{p.max_power_W} W", "no power limit")
    if req.max_power_W is not None and req.max_power_W != p.max_power_W:
        differs("max power", f"{p.max_power_W} W", f"{req.max_power_W} W")
    if req.modulus_bounds_Pa is not None:
        e = ProblemSpec.with_modulus_bounds(req.modulus_bounds_Pa)
        i = gene_index("modulus_Pa")
        if (e.lower[i], e.upper[i]) != (p.lower[i], p.upper[i]):
            differs("modulus bounds", f"{p.lower[i]:.4g}-{p.upper[i]:.4g} Pa", f"{e.lower[i]:.4g}-{e.upper[i]:.4g} Pa")
    # The calibration's cores or damping table as stored and as this machine derives them from the same
    # file: layer counts exactly, E and zeta within fileio.VALUE_RTOL (another machine's libm computes
    # E = E_s + (E_c - E_s) x^3 an ulp apart); the study resumes with its stored table, bit for bit.
    rows = lambda t: None if t is None else [list(r) for r in t]  # noqa: E731
    for key, name, other, none, new in (("damping_table", "damping calibration", "another", "none (damping searched)",
                                         "this one"),
                                        ("cores", "printable cores", "another calibration's", "none (continuous E)",
                                         "this calibration's")):
        if getattr(req, key) is not None:  # the table this machine derives from the calibration, as stored
            e = ProblemSpec.with_modulus_bounds(**{key: getattr(req, key)})
            if first_difference(rows(getattr(e, key)), rows(getattr(p, key))) is not None:
                differs(name, other if getattr(p, key) else none, new)
    for name, old, new in (("stiffness", p.stiffness.kind, req.stiffness), ("planform", p.planform, req.planform)):
        if new is not None and new != old:
            differs(name, old, new)
    if req.robust_samples and req.robust_samples != p.robust_samples:
        differs("robust samples", p.robust_samples or "none (a nominal study)", req.robust_samples)
    if req.objectives is not None and tuple(req.objectives) != p.objectives:
        differs("objectives", p.objectives, tuple(req.objectives))
    if req.generations is not None:
        return msgspec.structs.replace(stored, generations=req.generations)
    return stored


def set_results(pop, F: np.ndarray, G: np.ndarray, ev: Evaluation) -> None:
    """Put evaluated objectives, constraints and the evaluator's numbers on pymoo individuals."""
    set_evaluated(pop, F, G)
    for name in FIELDS:
        pop.set(name, getattr(ev, name))


def evaluation_of(pop) -> Evaluation:
    return Evaluation(**{f: np.asarray(pop.get(f), dtype=float).reshape(-1) for f in FIELDS})


def rebuild_population(stored: dict):
    """A pymoo Population equal, attribute for attribute, to the one that was stored."""
    pop = new_population(stored["X"])
    set_results(pop, stored["F"], stored["G"], stored["evaluation"])
    for ind, i, rank, cd in zip(pop, stored["ids"], stored["rank"], stored["crowding"]):
        ind.set("db_id", int(i))
        ind.set("rank", rank)
        ind.set("crowding", None if cd is None else np.float64(cd))
    return pop


def hypervolume(spec: ProblemSpec, F: np.ndarray) -> float:
    """Hypervolume of feasible objective vectors ``F`` (pymoo's minimised form) against the
    point of a fin that does not work (each objective's ``fallback``); its SI unit is the
    product of the objectives' (:func:`fin_designer.optimize.problem.hypervolume_unit`; for
    speed x efficiency and speed x cost of transport: m/s)."""
    ref = np.array([o.sign * o.fallback for o in objectives_of(spec.objectives)])
    F = F[np.all(F < ref, axis=1)]
    return hypervolume_indicator(F, ref) if len(F) else 0.0


def combined_stats(spec: ProblemSpec, pops) -> dict:
    """Over the union of populations ``pops``: the best feasible speed and efficiency (the progress
    table's columns), the best feasible value of each study objective (``best``: field -> SI value,
    in the objective's direction) and the hypervolume."""
    F = np.concatenate([p.get("F") for p in pops])
    feas = np.concatenate([p.get("CV")[:, 0] for p in pops]) <= 0
    ev = Evaluation.concat([evaluation_of(p) for p in pops])
    if not feas.any():
        return {"best_speed_m_s": None, "best_efficiency": None, "hypervolume": 0.0,
                "best": {o.field: None for o in objectives_of(spec.objectives)}}
    best = {}
    for o in objectives_of(spec.objectives):
        values = getattr(ev, o.field)[feas]
        best[o.field] = (None if not np.isfinite(values).any()
                         else float(np.nanmax(values) if o.sense == "max" else np.nanmin(values)))
    return {"best_speed_m_s": float(np.nanmax(ev.speed_m_s[feas])),
            "best_efficiency": float(np.nanmax(ev.efficiency[feas])), "hypervolume": hypervolume(spec, F[feas]),
            "best": best}
