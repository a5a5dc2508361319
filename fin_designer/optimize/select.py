"""Name Fin1..FinN: designs that differ as printed parts, on or near the combined front.

The rule, and why, is docs/study.md "Selecting Fin1..FinN": candidates are the front at or above
the minimum speed, then the study's feasible designs within ``tolerance`` of it
(:func:`front_distance`); any two fins are ``separation`` apart as parts (:func:`part_distance`,
the modulus as printed: :func:`printed_modulus`) and ``perf_separation`` apart in every objective
as printed; Fin1 is the best front design in the first objective, each next fin the candidate
farthest in normalised objective space from those chosen (:func:`choose_distinct`). Predictions
are of the printed part: a printable-cores study's stored evaluation, else each candidate's
printed part simulated (:mod:`fin_designer.optimize.printed`) when a calibration is known.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.design import GENE_NAMES, FinDesign
from fin_designer.errors import InputError, StudyError
from fin_designer.optimize.damping import default_or_given_calibration
from fin_designer.optimize.front import combined_front
from fin_designer.optimize.printed import predict_printed
from fin_designer.optimize.problem import objectives_and_constraints
from fin_designer.optimize.robust_select import robust_check
from fin_designer.optimize.store import study_inputs
from fin_designer.optimize.solutions import (DEFAULT_MIN_SPEED_M_S, DEFAULT_SEPARATION, DEFAULT_TOLERANCE, NamedSolution, Part,
                                    SOLUTIONS, SolutionSet, check_latest_record, record_latest, save_solutions)
from fin_designer.ownership import Outputs
from fin_designer.stiffness import nearest

#: The metrics (simulate.evaluate.METRIC_NAMES) a named fin carries as its prediction.
PREDICTED = ("speed_m_s", "efficiency", "power_W", "effective_power_W", "froude_efficiency", "fin_power_W",
             "peak_torque_N_m", "window_speed_change", "cost_of_transport", "thrust_N", "heading_drift_rad",
             "max_joint_angle_rad")
_PART = ("length_m", "height_m", "modulus_Pa")


def part_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest relative difference in (length, height, modulus) between part rows ``a`` (n, 3)
    and ``b`` (3,) or (n, 3), each relative to the pair's mean."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b) / (0.5 * (np.abs(a) + np.abs(b))), axis=-1)


def printed_modulus(modulus_Pa: np.ndarray, spec) -> np.ndarray:
    """The modulus each design will be printed with, Pa: the achieved modulus of the core it snaps
    to (nearest achieved modulus, as the export snaps) when the study knows the printable cores
    (its damping calibration table lists them), else the design modulus itself. Two designs whose
    moduli snap to one core are one printed part."""
    E = np.asarray(modulus_Pa, dtype=float)
    table = spec.damping_table
    if not table:
        return E.copy()
    cores = np.array([row[0] for row in table])
    return cores[nearest(cores, E)]


def front_distance(points: np.ndarray, front: np.ndarray, signs=None, chunk: int = 4096) -> np.ndarray:
    """Distance from the front (see the module doc) of objective rows ``points`` (n, k) from the
    rows ``front`` (m, k), values nonzero on the front. ``signs``: per objective -1 where it is
    maximised, +1 where minimised (pymoo's factor, ``Objective.sign``); default all maximised."""
    points, front = np.asarray(points, float), np.asarray(front, float)
    signs = -np.ones(points.shape[1]) if signs is None else np.asarray(signs, float)
    points, front = points * signs, front * signs  # minimised form: a shortfall is an increase
    scale = np.abs(front)
    out = np.empty(len(points))
    for lo in range(0, len(points), chunk):
        p = points[lo:lo + chunk, None, :]
        short = np.max((p - front[None, :, :]) / scale[None, :, :], axis=2)
        out[lo:lo + chunk] = np.maximum(np.min(short, axis=1), 0.0)
    return out


#: Two named fins whose printed parts swim within this fraction of each other in every objective
#: are one fin (a lab could not tell them apart in a tank).
DEFAULT_PERF_SEPARATION = 0.02


def performance_distance(objectives: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Largest relative difference in any objective between rows ``objectives`` (n, k) and ``row`` (k,)."""
    row = np.asarray(row, float)
    return np.max(np.abs(np.asarray(objectives, float) - row) / np.where(row != 0, np.abs(row), 1.0), axis=1)


def choose_distinct(parts: np.ndarray, objectives: np.ndarray, distance: np.ndarray, count: int,
                    separation: float, perf_separation: float = 0.0, usable=None,
                    first_accepted=None) -> list[int]:
    """Indices of up to ``count`` candidates (see the module doc), the first the first usable row.

    ``usable`` (bool (n,)): rows that may be named at all (e.g. whose printed part is feasible).
    ``first_accepted(candidates) -> i | None`` (optional, e.g. the robustness rule,
    ``RobustCheck.first``): the first of a pick's candidates, in order, that may be named; the
    ones before it are skipped from now on. Default: every candidate may be."""
    if first_accepted is None:
        def first_accepted(candidates):
            return candidates[0] if candidates else None
    span = np.ptp(objectives, axis=0)
    scaled = (objectives - objectives.min(axis=0)) / np.where(span > 0, span, 1.0)
    refused = np.zeros(len(parts), bool) if usable is None else ~np.asarray(usable, bool)

    def pick_from(candidates) -> int | None:
        """The first accepted candidate; the ones before it are refused from now on."""
        candidates = [int(i) for i in candidates]
        pick = first_accepted(candidates)
        refused[candidates[:candidates.index(pick)] if pick is not None else candidates] = True
        return pick

    first = pick_from(np.flatnonzero(~refused))
    if first is None:
        return []
    chosen = [first]
    while len(chosen) < count:
        sep = np.min(np.stack([part_distance(parts, parts[c]) for c in chosen]), axis=0)
        perf = np.min(np.stack([performance_distance(objectives, objectives[c]) for c in chosen]), axis=0)
        ok = (sep >= separation) & (perf >= perf_separation) & ~refused
        if not ok.any():
            break
        spread = np.min(np.stack([np.linalg.norm(scaled - scaled[c], axis=1) for c in chosen]), axis=0)
        order = np.lexsort((distance, -np.round(spread, 9)))
        pick = pick_from(order[ok[order]])
        if pick is None:
            break
        chosen.append(pick)
    return chosen


def select_solutions(study_dir, count: int = 4, out=None, min_speed_m_s: float | None = DEFAULT_MIN_SPEED_M_S,
                     separation: float = DEFAULT_SEPARATION, tolerance: float = DEFAULT_TOLERANCE,
                     calibration=None, perf_separation: float = DEFAULT_PERF_SEPARATION,
                     robust=True, record_as: str | None = "select",
                     force: bool = False) -> tuple[SolutionSet, Path, dict]:
    """Name ``count`` distinct fins (module doc), write them (default ``<study>/solutions.toml``)
    and return (the solutions, the path written, a report: ``asked``, ``named``, ``separation``,
    ``tolerance``, per fin ``front_distance``, and ``note`` when fewer than asked were found).

    min_speed_m_s : only designs at least this fast, m/s (None: all); separation : least part
        distance between two fins; tolerance : largest distance from the front of a fin.
    calibration : for a continuous-E study, the Calibration (or path) whose printed parts are
        predicted (default ``calibration/calibration.toml`` when present; ``False``: none, the
        designs as evaluated; ignored for a printable-cores study, whose designs are printed parts
        already).
    perf_separation : least performance distance between two fins' printed parts.
    robust : ``True`` (default: :class:`fin_designer.optimize.robust_select.RobustCheck` with its defaults),
        a RobustCheck, or ``False``: name only fins that pass its rule, skipping the others with
        their numbers (``report["skipped"]``); each named fin carries its robustness.
    record_as : the command recorded as having written the file, so that ``simulate``/``export
        --solution`` read it by default (fin_designer.optimize.solutions.resolve_solutions); None: no record.
    force : replace an ``out`` fin-designer did not write (never the study's own files).
    """
    if count < 1:
        raise InputError(f"count must be >= 1, got {count}")
    if not 0 <= separation < 2:
        raise InputError(f"separation must be a fraction in [0, 2), got {separation}")
    if not 0 <= tolerance < 1:
        raise InputError(f"tolerance must be a fraction in [0, 1), got {tolerance}")
    target = Path(out) if out is not None else Path(study_dir) / "solutions.toml"
    Outputs(study_inputs(study_dir), force).file(target, SOLUTIONS)
    if record_as:  # the record is written last: a bad record path is refused before anything is written
        check_latest_record()
    front = combined_front(study_dir)
    c, every = front.columns, front.feasible_all
    fast = np.ones(len(front), bool) if min_speed_m_s is None else c["speed_m_s"] >= min_speed_m_s
    if not fast.any():
        part = "" if min_speed_m_s is None else f" at >= {min_speed_m_s * 100:g} cm/s"
        fix = "lower --min-speed or run more generations" if min_speed_m_s else \
            "nothing in the study is feasible: run more generations, or check the power limit and the genome"
        raise StudyError(f"the front of {study_dir} has no design{part}; {fix}")
    objectives = front.objectives
    fields = [o.field for o in objectives]
    signs = np.array([o.sign for o in objectives])
    front_obj = np.column_stack([c[f][fast] for f in fields])
    worst = np.max(front_obj * signs, axis=0)  # minimised form: the front's worst value per objective
    pool = np.isin(every["id"], c["id"][fast], invert=True) & np.all(
        np.column_stack([every[f] for f in fields]) * signs <= worst + tolerance * np.abs(worst), axis=1)
    if min_speed_m_s is not None:
        pool &= every["speed_m_s"] >= min_speed_m_s
    near = {k: v[pool] for k, v in every.items()}
    dist = front_distance(np.column_stack([near[f] for f in fields]), front_obj, signs)
    near = {k: v[dist <= tolerance] for k, v in near.items()}
    dist = dist[dist <= tolerance]
    # candidates: front first (fastest first, distance 0), then the near-front designs
    cand = {k: np.concatenate([c[k][fast], near[k]]) for k in c}
    cand_dist = np.concatenate([np.zeros(int(fast.sum())), dist])
    genes = np.column_stack([cand[g] for g in front.gene_names])
    printed = _printed(front, genes, cand, calibration)
    pg = printed["genes"]
    parts = np.column_stack([pg[:, GENE_NAMES.index(p)] for p in _PART])
    spec = front.settings.problem
    parts = np.column_stack([parts, spec.stiffness.part_axes(pg)])  # a graded part: its tip's core too
    if printed["mode"] == "none":
        parts[:, 2] = printed_modulus(parts[:, 2], front.settings.problem)
    pred = printed["values"]
    objective_values = np.column_stack([pred[f] for f in fields])
    usable = printed["usable"] & np.all(np.isfinite(objective_values), axis=1)
    check = robust_check(robust, front, pg, pred["speed_m_s"])  # the printed parts' tolerances
    picked = choose_distinct(parts, np.nan_to_num(objective_values), cand_dist, count, separation,
                             perf_separation, usable, first_accepted=check.first if check is not None else None)
    first = objectives[0]
    picked = sorted(picked, key=lambda i: first.sign * pred[first.field][i])
    sols = []
    for k, i in enumerate(picked, 1):
        predicted = {p: float(pred[p][i]) for p in PREDICTED if p in pred and np.isfinite(pred[p][i])}
        predicted["front_distance"] = float(cand_dist[i])
        part = spec.stiffness.part_cores(pg[i])
        if np.isfinite(printed["layers"][i]):
            part["core_layers"] = int(printed["layers"][i])
        for g in ("modulus_Pa", "damping_ratio"):
            j = GENE_NAMES.index(g)
            if genes[i, j] != pg[i, j]:
                part[f"designed_{g}"] = float(genes[i, j])
        sols.append(NamedSolution(f"Fin{k}", FinDesign.from_genes(pg[i], spec.stiffness.layout), predicted, part=Part(**part),
                                  robustness=check.robustness_of(i) if check is not None else {}))
    report = {"asked": count, "named": len(sols), "objectives": [o.name for o in objectives],
              "separation": separation, "tolerance": tolerance,
              "min_speed_m_s": min_speed_m_s, "front_designs": int(fast.sum()),
              "near_front_designs": len(dist), "front_distance": [s.predicted["front_distance"] for s in sols],
              "prediction": printed["note"], "perf_separation": perf_separation,
              "n_printed_infeasible_dropped": int(np.sum(~usable))}
    if check is not None:
        report.update(check.report())
    if len(sols) < count:
        report["note"] = (f"only {len(sols)} distinct part(s) (length, height or modulus {separation:.0%} apart, "
                          f"printed performance {perf_separation:.0%} apart) "
                          f"on or within {tolerance:.0%} of the front, fewer than the {count} asked for")
    if not sols:  # nothing to name: say why, and write no empty solutions file
        skipped = len(report.get("skipped", ()))
        raise StudyError(f"select named no fin: {report['note']}"
                         + (f"; {skipped} candidate(s) failed the robustness rule" if skipped else "")
                         + "; lower --separation, raise --tolerance"
                         + (" or --robust-speed-drop" if skipped else "") + ", or run a larger study")
    # relative to the project root (inside it) or to the solutions file: no local absolute path
    source = paths.relative_name(front.study_dir, target.parent)
    result = SolutionSet(tuple(sols), source, target)
    save_solutions(target, result, source=source, header=(
        f"fin-designer named solutions (SI units), picked by `fin-designer select` from {source}:\n"
        f"distinct printed parts (length, height or modulus at least {separation:.0%} apart) on the combined "
        f"front or within {tolerance:.0%} of it"
        + ("" if min_speed_m_s is None else f", at speeds >= {min_speed_m_s * 100:g} cm/s")
        + f"; objectives {', '.join(o.name for o in objectives)}; Fin1 best in {first.display}. "
          f"predicted: {printed['note']}; predicted.front_distance: 0 on the front."
        + (f"\n{check.header()}" if check is not None else "")))
    if record_as:
        record_latest(target, record_as)
    return result, target, report


def _printed(front, genes: np.ndarray, cand: dict, calibration) -> dict:
    """The printed parts of the candidates and their predictions (see the module doc): ``genes``,
    ``layers`` (NaN unknown), ``values`` (field -> array), ``usable`` (printed part feasible),
    ``mode`` ('study', 'simulated' or 'none') and a ``note`` for the output."""
    spec = front.settings.problem
    n = len(genes)
    if spec.printable:
        return {"genes": genes, "layers": spec.stiffness.layers(genes)[:, 0], "values": cand, "usable": np.ones(n, bool),
                "mode": "study", "note": "the printed parts, as the printable-cores study evaluated them"}
    if calibration is False:
        cal = None
    elif hasattr(calibration, "allowed_cores"):
        cal = calibration
    else:
        cal = default_or_given_calibration(calibration)
    if cal is None:
        return {"genes": genes, "layers": np.full(n, np.nan), "values": cand, "usable": np.ones(n, bool),
                "mode": "none", "note": "the designs as the study evaluated them (no calibration: the printed "
                                        "core is not known)"}
    pg, layers, ev = predict_printed(genes, front.robot, cal, evaluator=front.settings.evaluator,
                                     layout=front.settings.problem.stiffness.layout)
    _, G = objectives_and_constraints(spec, pg, ev)
    values = dict(ev.as_dict())
    return {"genes": pg, "layers": layers.astype(float), "values": values,
            "usable": ev.valid & np.all(G <= 0, axis=1), "mode": "simulated",
            "note": "the printed parts (nearest allowed core of the calibration"
                    + (f" fitted to {cal.source_path}" if cal.source_path else "")
                    + ", its calibrated E and damping), simulated at selection"}
