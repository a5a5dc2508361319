"""Which tank trials to run next (`fin-designer plan`): the few swims and prints that pin the model.

A trial condition is a printed part (a printed fin or a candidate print) at its design gait or at
a gait of the ``--gaits`` grid the servo can drive. With the slopes ``validate --fit`` uses
(:func:`fin_designer.validate.fit.sensitivities`, theta = ln(c / c_profile)), one trial at condition
i adds the information F_i = a_i a_i^T + b_i b_i^T, a_i = (d v_i / d theta) / (speed_sd v_i),
b_i = (d P_i / d theta) / (power_sd P_i) (0 without power), and :func:`greedy` adds the trials that
most raise log det of the information (``d-optimal``) or most lower the ship fins' predicted speed
and efficiency variance (``speed-variance``); n_i trials add n_i F_i, the J^T J that ``--fit`` inverts.

Today's information I_0 is that of the measured trials of ``--trials`` when given, else the inverse
of the profile's ``[fit]`` covariance (not both: a fitted profile's ``[fit]`` is the fit of those
trials). A coefficient with neither gets a default prior (sd of ln c = ``prior_sd``): it keeps the
criterion finite and is left out of the standard errors ``--fit`` is expected to give, as ``--fit``
does not have it. The formulas in full: docs/validation.md, "Planning the next trials".
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.design import GENE_LOWER, GENE_UPPER, DISPLAY_UNITS, GENE_NAMES, FinDesign, gene_index, stack_genes
from fin_designer.errors import InputError, require
from fin_designer.fileio import atomic_write_text
from fin_designer.optimize.printed import printed_design
from fin_designer.optimize.solutions import NamedSolution, Part, load_solutions
from fin_designer.optimize.study_files import read_front_csv
from fin_designer.ownership import Kind, Outputs, tagged
from fin_designer.profile_keys import parse_names
from fin_designer.robot import RobotProfile, load_robot
from fin_designer.validate.compare import settings_for
from fin_designer.validate.fit import sensitivities
from fin_designer.validate.trials import read_trials, same_gait

SPEED_SD = 0.03   # relative sd of one trial's speed (tank trials of small robotic fish repeat to a few %)
POWER_SD = 0.05   # relative sd of one trial's mean power
PRIOR_SD = 0.5    # default prior sd of ln c for a coefficient without a [fit] covariance
MIN_REPEATS = 2   # trials a new condition enters the plan with (--fit needs each fin's own scatter)
MIN_REDUCTION = 0.10  # a coefficient whose sd the plan reduces by less than this is called not pinned
CRITERIA = ("d-optimal", "speed-variance")
MAX_CANDIDATES = 24
#: The output kind of a plan (fin_designer/ownership.py): the ``# fin-designer plan:`` line :func:`plan_csv` writes.
TRIALS_PLAN = Kind("trials-plan", "a trials plan written by `plan`", tagged("# fin-designer plan:"))
_A, _F = gene_index("amplitude_rad"), gene_index("frequency_Hz")


class PlanError(InputError):
    """A plan request that cannot be answered (one line: the problem and the fix)."""


@dataclass(frozen=True)
class Condition:
    """Printed part number ``part`` (``fin``) at a gait; ``new_print``: a candidate that costs a print."""

    fin: str
    design: FinDesign
    new_print: bool
    design_gait: bool
    part: int
    measured: int = 0          # trials of it already measured (--trials)
    measured_power: int = 0
    next_trial: int = 1

    def trial(self, number) -> PlannedTrial:
        return PlannedTrial(self.fin, number, self.design.amplitude_rad, self.design.frequency_Hz, self.design_gait,
                            self.new_print, tuple(self.design.to_genes().tolist()))


@dataclass(frozen=True)
class PlannedTrial:
    fin: str
    trial: int
    amplitude_rad: float
    frequency_Hz: float
    design_gait: bool
    new_print: bool
    genes: tuple[float, ...] = ()   # SI genes of the part at this gait (what the model swims)


@dataclass(frozen=True)
class CoefficientPlan:
    name: str
    value: float
    se_today: float          # today's sd (the [fit] covariance or --trials; else the default prior, see ``today``)
    today: str               # "fit", "trials" or "default prior"
    se_after: float          # with the plan's trials: what --fit of all trials (today's and the plan's) gives
    se_plan_only: float      # --fit of the plan's trials alone (inf: they alone do not determine it)
    reduction: float         # 1 - se_after / se_today (se_after with the prior where --fit alone cannot)
    pinned: bool
    reason: str


@dataclass(frozen=True)
class Plan:
    trials: tuple[PlannedTrial, ...]
    coefficients: tuple[CoefficientPlan, ...]
    prints: tuple[str, ...]
    export_commands: tuple[str, ...]
    criterion: str
    criterion_today: float
    criterion_after: float
    speed_sd: float
    power_sd: float
    with_power: bool
    prior: str
    conditions: int
    gaits: int
    swims_simulated: int
    ship: tuple[str, ...]
    ship_rel_sd: dict = field(default_factory=dict)   # name -> (speed today, after, efficiency today, after)
    columns: str = "gait"    # "gait" (fin, amplitude, frequency) or "genes" (all six genes)
    synthetic: bool = False  # the carried trials come from a SYNTHETIC file
    carried: tuple = ()   # today's measured trials copied into the file: (PlannedTrial, speed_m_s, power_W | None)
    solutions_path: Path | None = None   # where the trials' fin names are looked up ("gait" columns)
    robot_name: str = ""
    command: str = ""
    text: str = ""
    written: Path | None = None
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """JSON-able, SI: coefficients keyed by their profile names (whose unit is in the name);
        the criterion in theta = ln c units (relative)."""
        return {
            "criterion": self.criterion, "criterion_today_relative": self.criterion_today,
            "criterion_after_relative": self.criterion_after,
            "noise": {"speed_sd_fraction": self.speed_sd, "power_sd_fraction": self.power_sd,
                      "with_power": self.with_power},
            "prior": self.prior, "n_conditions": self.conditions, "n_gaits": self.gaits,
            "n_swims_simulated": self.swims_simulated, "prints": self.prints,
            "export_commands": self.export_commands, "ship": self.ship,
            "ship_sd_relative": {k: {"speed_sd_relative_today": v[0], "speed_sd_relative_after": v[1],
                                     "efficiency_sd_relative_today": v[2], "efficiency_sd_relative_after": v[3]}
                                 for k, v in self.ship_rel_sd.items()},
            "coefficients": {c.name: asdict(c) for c in self.coefficients},
            "trials": [asdict(t) for t in self.trials], "columns": self.columns,
            "written": self.written, "notes": self.notes,
        }


# ---------------------------------------------------------------------------------------------- inputs

def gait_grid(robot: RobotProfile, spec: str = "4x4") -> list[tuple[float, float]]:
    """(amplitude_rad, frequency_Hz) points of an ``NAxNF`` grid over the genome's box whose peak shaft
    speed 2 pi A F is within the servo's no-load speed; rounded to 1 mrad and 0.01 Hz."""
    try:
        na, nf = (int(x) for x in spec.lower().split("x"))
    except ValueError:
        raise PlanError(f"--gaits {spec!r}: give NAxNF, e.g. 4x4 (amplitudes x frequencies)") from None
    if na < 1 or nf < 1 or na * nf > 400:
        raise PlanError(f"--gaits {spec!r}: give 1-400 gaits, e.g. 4x4")
    return [(round(float(a), 3), round(float(f), 2)) for a in np.linspace(GENE_LOWER[_A], GENE_UPPER[_A], na)
            for f in np.linspace(GENE_LOWER[_F], GENE_UPPER[_F], nf)
            if 2 * math.pi * a * f <= robot.servo_no_load_speed_rad_s]


def _candidates(path) -> tuple[list, object]:
    """(NamedSolution list, the SolutionSet they came from or None) from a front.csv or a solutions file."""
    path = Path(path)
    if path.suffix.lower() != ".csv":
        sols = load_solutions(path)
        return list(sols.solutions), sols
    cols, names = read_front_csv(path)
    shaped = [kind for kind, prefix in (("graded", "modulus_2"), ("planform", "height_2"))
              if any(c.startswith(prefix) for c in names)]
    if shaped:  # a front fin is given by its six genes (the trials file's columns, its export command)
        raise PlanError(f"--candidates {path}: a {shaped[0]} front; name candidates with `fin-designer select` into a "
                        f"solutions file and pass that (a plan's trials file gives a front fin by its six genes)")
    out = []
    for i in range(len(cols["speed_m_s"])):
        design = FinDesign(**{g: float(cols[g][i]) for g in GENE_NAMES})
        part = Part(core_layers=int(cols["core_layers"][i])) if "core_layers" in cols else Part()
        rid = int(cols["id"][i]) if "id" in cols else i + 1
        out.append(NamedSolution(f"F{rid}", design, {"speed_m_s": float(cols["speed_m_s"][i])}, part=part))
    return out, None


def _spread(cands: list, k: int) -> list:
    """At most ``k`` candidates spread evenly along the front by predicted speed."""
    if len(cands) <= k:
        return cands
    order = sorted(range(len(cands)), key=lambda i: cands[i].predicted.get("speed_m_s", 0.0))
    pick = np.unique(np.round(np.linspace(0, len(cands) - 1, k)).astype(int))
    return [cands[order[i]] for i in pick]


def _fit_information(robot: RobotProfile, names: list[str], values: np.ndarray):
    """(information in theta units (k, k), which names it covers) from the profile's [fit] covariance."""
    info = np.zeros((len(names), len(names)))
    have = [n for n in names if n in robot.fit_coefficients]
    if not have:
        return info, []
    idx = [robot.fit_coefficients.index(n) for n in have]
    mine = [names.index(n) for n in have]
    cov_t = np.array(robot.fit_covariance, dtype=float)[np.ix_(idx, idx)] / np.outer(values[mine], values[mine])
    if not np.min(np.linalg.eigvalsh(cov_t)) > 1e-12 * np.max(np.diag(cov_t)):
        raise PlanError(f"the robot profile's [fit] covariance of {', '.join(have)} is not positive definite "
                        f"(an eigenvalue <= 0: a coefficient with no uncertainty, or two known only as a combination); "
                        f"refit with `fin-designer validate --fit`, or remove the [fit] table to plan from the default prior")
    info[np.ix_(mine, mine)] = np.linalg.inv(cov_t)
    return info, have


# ---------------------------------------------------------------------------------------------- design

def _criterion(kind: str, M: np.ndarray, G: np.ndarray | None) -> np.ndarray:
    """Criterion value of information matrices ``M`` (..., k, k), larger is better."""
    if kind == "d-optimal":
        sign, logdet = np.linalg.slogdet(M)
        return np.where(sign > 0, logdet, -np.inf)
    return -np.einsum("sk,...kl,sl->...", G, np.linalg.inv(M), G)


def greedy(F: np.ndarray, I0: np.ndarray, swims: int, criterion: str, G, new_print: np.ndarray, part: np.ndarray,
           prints: int, measured: np.ndarray, min_conditions: int) -> np.ndarray:
    """Trials per condition (n,) for ``swims`` swims, each step the one with the largest gain per swim.

    ``F`` (n, k, k): one trial's information per condition, ``I0``: today's with the prior. A condition
    not yet swum (``measured`` 0) enters with :data:`MIN_REPEATS` trials; at most ``prints`` new parts;
    once the swims left only just reach ``min_conditions`` distinct conditions (``--fit`` needs as
    many as coefficients), only new ones are offered."""
    counts = np.zeros(len(F), dtype=int)
    printed: set[int] = set()
    M = I0
    current = float(_criterion(criterion, M[None], G)[0])
    left = swims
    while left > 0:
        entered = (counts > 0) | (measured > 0)
        m = np.where(entered, 1, min(MIN_REPEATS, left))
        allowed = ~new_print | np.isin(part, list(printed)) | (len(printed) < prints)
        need = min_conditions - int(entered.sum())
        if need > 0 and left <= need * MIN_REPEATS:
            allowed &= ~entered
        if not allowed.any():
            break
        value = _criterion(criterion, M[None] + m[:, None, None] * F, G)
        gain = np.where(allowed, (value - current) / m, -np.inf)
        best = int(np.argmax(gain))
        if not np.isfinite(gain[best]):
            break
        counts[best] += m[best]
        left -= m[best]
        M = M + m[best] * F[best]
        current = float(value[best])
        if new_print[best]:
            printed.add(int(part[best]))
    return counts


# ---------------------------------------------------------------------------------------------- the command

def plan_trials(*, fit: str, robot=None, solutions=None, trials=None, candidates=None, prints: int = 0,
                swims: int = 12, gaits: str = "4x4", criterion: str = "d-optimal", ship: str | None = None,
                speed_sd: float = SPEED_SD, power_sd: float = POWER_SD, prior_sd: float = PRIOR_SD,
                with_power: bool = True, max_candidates: int = MAX_CANDIDATES, out=None, force: bool = False,
                command: str = "") -> Plan:
    """Plan the next trials (module doc); write the trials CSV to ``out`` (atomically, last) if given."""
    require(criterion in CRITERIA, "--criterion", " or ".join(CRITERIA), criterion, error=PlanError)
    if swims is None or swims < 1:
        raise PlanError(f"--swims {swims}: a budget of 0 swims plans nothing; give --swims N >= 1 (trials in all)")
    require(prints is not None and prints >= 0, "--prints", "the number of new fins you can print (>= 0)", prints,
            error=PlanError)
    require(all(sd > 0 for sd in (speed_sd, power_sd, prior_sd)), "--speed-sd, --power-sd and --prior-sd",
            "relative standard deviations > 0", (speed_sd, power_sd, prior_sd), error=PlanError)
    if solutions is None and trials is None and candidates is None:
        raise PlanError("no fins to plan with: give the printed fins (--solutions FILE and/or --trials FILE) "
                        "and/or candidates for new prints (--candidates front.csv or a solutions file)")
    if out is not None:
        if not str(out).lower().endswith(".csv"):
            raise PlanError(f"--out {out}: the plan is a trials CSV; name it *.csv")
        robot_path = Path(robot) if isinstance(robot, (str, Path)) else paths.default_robot_path()
        Outputs((solutions, trials, candidates, robot_path), force).file(out, TRIALS_PLAN)
    profile = robot if isinstance(robot, RobotProfile) else load_robot(robot)
    coefs = parse_names(profile, fit)
    names, fields_ = [n for n, _ in coefs], [f for _, f in coefs]
    values = np.array([getattr(profile, f) for f in fields_], dtype=float)
    zero = [n for n, v in zip(names, values) if not v > 0]
    if zero:
        raise PlanError(f"{', '.join(zero)} is 0 in the robot profile; the fit scales it, so give it a positive value")

    # the parts: the printed fins (the solutions file's and the trials file's), then the candidates
    sols = load_solutions(solutions) if solutions is not None else None
    parts: dict[str, tuple[FinDesign, bool]] = {}   # name -> (the part at its design gait, a new print)
    if sols is not None:
        parts |= {s.name: (printed_design(s), False) for s in sols.solutions}
    swum, carried, uncopied = [], [], []   # carried: today's trials, copied into the plan's file
    tr = None
    if trials is not None:
        tr = read_trials(trials, sols)
        for f in tr.fins:
            fin = f.fin
            parts.setdefault(fin, (f.design, False))
            numbers = [int(t) for t in f.trials if str(t).isdigit()]
            swum.append(Condition(fin, f.design, False, False, list(parts).index(fin), f.n, int(f.power_W.size),
                                  max(numbers, default=f.n) + 1))
            if f.power_W.size not in (0, f.n):  # some trials' powers only: the rows cannot be copied
                uncopied.append(f.name)
                continue
            carried += [(swum[-1].trial(label), float(f.speeds_m_s[k]), float(f.power_W[k]) if f.power_W.size else None)
                        for k, label in enumerate(f.trials)]
    cand_sols, cand_set = [], None
    if candidates is not None:
        cand_sols, cand_set = _candidates(candidates)
        if not cand_sols:
            raise PlanError(f"--candidates {candidates}: no candidate fins in it; pass a study's front.csv or a "
                            f"solutions file with named fins")
        taken = {p.casefold() for p in parts}
        cand_sols = _spread([s for s in cand_sols if s.name.casefold() not in taken], max_candidates)
        parts |= {s.name: (printed_design(s), True) for s in cand_sols}
    if prints > 0 and not cand_sols:
        raise PlanError(f"--prints {prints}: no candidates for new prints; pass --candidates FILE (a study's "
                        f"front.csv or a solutions file), or --prints 0 to swim the printed fins only")
    if all(new for _, new in parts.values()) and prints == 0:
        raise PlanError("--prints 0 and no printed fins: nothing can be swum; allow new prints (--prints K) or "
                        "name the printed fins (--solutions FILE / --trials FILE)")
    part_names = list(parts)

    # conditions: every part at its design gait and at every grid gait; the measured trials' with their counts
    grid = gait_grid(profile, gaits)
    conds: list[Condition] = []
    for k, (name, (d, new)) in enumerate(parts.items()):
        seen = []
        for a, f in [(d.amplitude_rad, d.frequency_Hz), *grid]:
            if not any(same_gait((a, f), s) for s in seen):
                conds.append(Condition(name, replace(d, amplitude_rad=a, frequency_Hz=f), new, not seen, k))
                seen.append((a, f))
    for m in swum:
        hit = [i for i, c in enumerate(conds) if c.fin == m.fin
               and np.allclose(c.design.to_genes(), m.design.to_genes(), rtol=1e-9, atol=0)]
        if hit:
            conds[hit[0]] = replace(conds[hit[0]], measured=m.measured, measured_power=m.measured_power,
                                    next_trial=m.next_trial)
        else:
            conds.append(m)

    # the information: one trial's per condition, today's, the default prior
    sens = sensitivities(stack_genes([c.design for c in conds]), profile, fields_, settings_for(tr) if tr else None)
    usable = sens.ok & (sens.speed_m_s > 0) & (sens.power_W > 0) & ~(sens.servo_envelope_use > 1.0)
    a = np.where(usable[:, None], sens.d_speed / (speed_sd * sens.speed_m_s[:, None]), 0.0)
    b = np.where(usable[:, None], sens.d_power / (power_sd * sens.power_W[:, None]), 0.0)
    F = a[:, :, None] * a[:, None, :]
    if with_power:
        F = F + b[:, :, None] * b[:, None, :]
    measured = np.array([c.measured for c in conds])
    measured_p = np.array([c.measured_power for c in conds])
    I_trials = np.einsum("i,ik,il->kl", measured, a, a) + np.einsum("i,ik,il->kl", measured_p, b, b)
    I_fit, covered = _fit_information(profile, names, values)
    ignored = covered if tr is not None else []   # the [fit] is taken to be the fit of these trials: count them once
    if ignored:
        I_fit, covered = np.zeros_like(I_fit), []
    I_data = I_fit + I_trials
    I_prior = np.diag([0.0 if n in covered else 1.0 / prior_sd ** 2 for n in names])
    I0 = I_data + I_prior

    # ship fins (speed-variance): each one's relative slopes of speed and efficiency
    G, ship_names = None, ()
    if criterion == "speed-variance" or ship:
        if not ship:
            raise PlanError("--criterion speed-variance needs the fins you mean to ship: --ship NAME[,NAME...]")
        ship_names = tuple(s.strip() for s in ship.split(",") if s.strip())
        rows = []
        for s in ship_names:
            hit = [i for i, c in enumerate(conds) if c.fin.casefold() == s.casefold() and c.design_gait]
            if not hit:
                raise PlanError(f"--ship {s}: not a printed fin or candidate of this plan (known: "
                                f"{', '.join(part_names)})")
            if not usable[hit[0]]:
                raise PlanError(f"--ship {s}: the model cannot swim it at its design gait on this profile; "
                                f"ship another")
            rows.append(hit[0])
        rows = np.array(rows)
        G = np.concatenate([sens.d_speed[rows] / sens.speed_m_s[rows, None],
                            sens.d_efficiency[rows] / sens.efficiency[rows, None]])
    crit_G = G if criterion == "speed-variance" else None
    counts = greedy(F, I0, swims, criterion, crit_G, np.array([c.new_print for c in conds]),
                    np.array([c.part for c in conds]), prints, measured, min_conditions=len(names))
    I_new = np.einsum("i,ikl->kl", counts, F)
    crit_today = float(_criterion(criterion, I0[None], crit_G)[0])
    crit_after = float(_criterion(criterion, (I0 + I_new)[None], crit_G)[0])
    coefficients = _coefficient_plans(names, values, I_data, I_prior, I_new, F[usable],
                                      "trials" if tr is not None else "fit" if covered else "")
    ship_rel = {}
    if G is not None:
        S0, S1 = np.linalg.inv(I0), np.linalg.inv(I0 + I_new)
        sd = [[math.sqrt(g @ S @ g) for S in (S0, S1)] for g in G]
        ship_rel = {s: (*sd[j], *sd[len(ship_names) + j]) for j, s in enumerate(ship_names)}

    planned = sorted((conds[i].trial(conds[i].next_trial + t) for i in np.flatnonzero(counts) for t in range(counts[i])),
                     key=lambda t: (part_names.index(t.fin), not t.design_gait, t.amplitude_rad, t.frequency_Hz, t.trial))
    new_prints = tuple(dict.fromkeys(t.fin for t in planned if t.new_print))
    # the file's columns: fin names when one solutions file names every fin, else the six genes
    lookup = sols if sols is not None else cand_set
    rows_fins = list(dict.fromkeys(t.fin for t in [*planned, *(c[0] for c in carried)]))
    columns = "gait"
    if any(lookup is None or f not in lookup.names() for f in rows_fins) or (cand_sols and cand_set is None) \
            or (sols is not None and cand_set is not None and Path(candidates).resolve() != Path(solutions).resolve()):
        columns = "genes"
        wide = [f for f in rows_fins if len(parts[f][0].gene_names) > len(GENE_NAMES)]
        if wide:
            raise PlanError(f"{', '.join(wide)} is graded and its name is not in one solutions file with the other "
                            f"fins; put the printed fins and candidates in one solutions file (`fin-designer select`)")
    exports = tuple(f"fin-designer export --solution {f} --solutions {lookup.path}" if columns == "gait"
                    else _export_command(f, parts[f][0]) for f in new_prints)
    lost = [conds[i].fin for i in np.flatnonzero(~usable & (measured > 0))]
    notes = []
    if lost:
        notes.append(f"measured trials of {', '.join(dict.fromkeys(lost))} add no information: the model cannot swim "
                     f"them on this profile (or their slope crosses a fold cliff)")
    if uncopied:
        notes.append(f"today's trials are not copied into the plan's file ({', '.join(uncopied)} has powers for some "
                     f"trials only): put the plan's rows and today's in one file to fit them together")
    elif carried:
        notes.append(f"the plan's file starts with today's {len(carried)} measured trials of --trials: fill in the new "
                     f"rows and `validate` fits them all together")
    n_off = int((~usable).sum())
    if n_off:
        notes.append(f"{n_off} of {len(conds)} trial conditions left out: the model cannot swim them, their slope "
                     f"crosses a fold cliff, or the servo's torque-speed envelope is exceeded")
    plan = Plan(tuple(planned), coefficients, new_prints, exports, criterion, crit_today, crit_after, speed_sd,
                power_sd, with_power, _today_text(names, covered, ignored, tr is not None, prior_sd),
                len(conds), len(grid), sens.n_swims, ship_names, ship_rel, columns,
                solutions_path=lookup.path if columns == "gait" and lookup is not None else None,
                robot_name=profile.name, carried=() if uncopied else tuple(carried),
                synthetic=bool(tr is not None and tr.synthetic and carried), command=command, notes=tuple(notes))
    plan = replace(plan, text=plan_csv(plan))
    if out is not None:
        plan = replace(plan, written=atomic_write_text(out, plan.text))  # an OSError is one ExportError
    return plan


def _today_text(names, covered, ignored, have_trials, prior_sd) -> str:
    """Where today's information comes from, for the output and the file's comments."""
    uncovered = [n for n in names if n not in covered]
    parts = []
    if covered:
        parts.append(f"the profile's [fit] covariance for {', '.join(covered)}")
    if have_trials:
        parts.append("the measured trials of --trials (their information from the noise model)")
    if uncovered:
        parts.append(f"a default prior sd of ln c = {prior_sd:g} (about +-{(math.exp(prior_sd) - 1) * 100:.0f} %) for "
                     f"{', '.join(uncovered)} (no [fit] covariance; it only keeps the criterion finite, --fit does "
                     f"not have it)")
    text = "; ".join(parts)
    if ignored:
        text += (f" (the profile's [fit] covariance of {', '.join(ignored)} is not added: with --trials it is "
                 f"taken to be the fit of those trials, which would count them twice)")
    return text


def _se(M: np.ndarray) -> np.ndarray:
    """sqrt(diag(M^-1)), inf where M is singular along that coefficient."""
    w, V = np.linalg.eigh(M)
    tol = 1e-10 * max(float(np.max(np.abs(w))), 1e-300)
    singular = ((w <= tol) & (np.abs(V) > 1e-6)).any(axis=1)
    return np.where(singular, math.inf, np.sqrt(np.sum(V ** 2 / np.where(w > tol, w, 1.0), axis=1)))


def _coefficient_plans(names, values, I_data, I_prior, I_new, F_offer, today):
    """Per coefficient: today's and the expected standard errors, and whether (else why not) the plan pins it."""
    se_today_data, se_after, se_plan_only = _se(I_data), _se(I_data + I_new), _se(I_new)
    se_prior_after, se_prior_today = _se(I_data + I_prior + I_new), _se(I_data + I_prior)
    S = np.linalg.inv(I_data + I_prior + I_new)
    corr = S / np.sqrt(np.outer(np.diag(S), np.diag(S)))
    k = len(names)
    reach = np.sqrt(np.max(F_offer[:, range(k), range(k)], axis=0)) if len(F_offer) else np.zeros(k)
    out = []
    for j, (n, v) in enumerate(zip(names, values)):
        st = se_today_data[j] if math.isfinite(se_today_data[j]) else se_prior_today[j]
        src = today if math.isfinite(se_today_data[j]) and today else "default prior"
        after = se_after[j] if math.isfinite(se_after[j]) else se_prior_after[j]
        red = 1.0 - after / st
        pinned = math.isfinite(se_after[j]) and red > MIN_REDUCTION and reach[j] > 1e-9
        other = _partner(corr, j, names)
        reason = ""
        if not reach[j] > 1e-9:
            reason = ("it does not change the simulated speed or power of any fin or gait on offer (its column of the "
                      "Jacobian is 0): no trial can measure it")
        elif not math.isfinite(se_after[j]):
            reason = ("the planned trials cannot separate it" + (f" from {other}" if other else "")
                      + " (information singular along it); allow more prints or gaits, or fit fewer coefficients")
        elif not red > MIN_REDUCTION:
            reason = (f"the best affordable plan reduces its sd by only {red * 100:.0f} % (< {MIN_REDUCTION:.0%})"
                      + (f": it acts on every trial on offer almost like {other}" if other else
                         f": one trial moves speed or power by at most {reach[j] * SPEED_SD * 0.1 * 100:.2g} % per "
                         f"10 % change of it, small against the trial noise"))
        out.append(CoefficientPlan(n, float(v), float(v * st), src, float(v * after),
                                   float(v * se_plan_only[j]), float(red), bool(pinned), reason))
    return tuple(out)


def _partner(corr, j, names) -> str:
    """The coefficient ``j`` is most correlated with, when more than 0.9 ("" otherwise)."""
    c = np.abs(corr[j].copy())
    c[j] = 0
    k = int(np.argmax(c)) if len(c) > 1 else -1
    return f"{names[k]} (posterior correlation {corr[j, k]:+.2f})" if k >= 0 and c[k] > 0.9 else ""


def _export_command(fin: str, design: FinDesign) -> str:
    """`fin-designer export` of a fin given by its six genes (the export flags, each the gene's first
    word, in display units)."""
    return f"fin-designer export --name {fin} " + " ".join(
        f"--{g.split('_')[0]} {DISPLAY_UNITS[g].show(getattr(design, g)):.6g}" for g in GENE_NAMES)


def plan_csv(plan: Plan, measured=None, comments=()) -> str:
    """The trials file to fill in, in the trials file's own columns, with empty speed_cm_s and power_W;
    ``measured``: (speed_m_s, power_W) per planned trial to fill them (synthetic trials), ``comments``
    extra comment lines (e.g. the word SYNTHETIC)."""
    sols = f" --solutions {plan.solutions_path}" if plan.solutions_path is not None else ""
    if plan.synthetic and not comments:
        comments = ("SYNTHETIC: today's trials below are copied from a SYNTHETIC trials file",)
    genes = GENE_NAMES[:2] if plan.columns == "gait" else GENE_NAMES
    lines = [f"# {c}" for c in comments] + [
        f"# fin-designer plan: {plan.command or 'fin-designer plan'}",
        f"# date_utc {_dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()}; robot {plan.robot_name}; "
        f"criterion {plan.criterion}; noise per trial: speed sd {plan.speed_sd:.0%}, power sd {plan.power_sd:.0%}",
        f"# today's information: {plan.prior}",
        "# expected standard errors (validate --fit of today's trials and these): "
        + "; ".join(f"{c.name} {c.value:.4g} +- {c.se_today:.2g} -> +- {c.se_after:.2g}" for c in plan.coefficients),
        "# Fill in speed_cm_s (and power_W: the model's servo shaft power, docs/model.md) for every row, then run",
        f"# fin-designer validate THIS.csv{sols} --fit {','.join(c.name for c in plan.coefficients)}",
        *([f"# new prints: {', '.join(plan.prints)} (export commands in the plan's output)"] if plan.prints else []),
        ",".join(["fin", "trial", *(DISPLAY_UNITS[g].column for g in genes), "speed_cm_s", "power_W"]),
    ]
    rows = [*plan.carried, *((t, *(measured[k] if measured is not None else (None, None)))
                             for k, t in enumerate(plan.trials))]
    for t, v, p in rows:
        cells = [t.fin, str(t.trial), *(repr(DISPLAY_UNITS[g].show(x)) for g, x in zip(genes, t.genes))]
        if v is None:
            cells += ["", ""]
        else:
            cells += [f"{v * 100:.6g}", f"{p:.6e}" if p is not None and math.isfinite(p) else ""]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
