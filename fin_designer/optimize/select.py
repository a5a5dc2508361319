"""Name designs Fin1..FinN spread along the combined front and write a solutions file.

The front (sorted fastest first) is normalised to [0, 1] in both objectives and its polyline
arc length measured; the N designs nearest to N evenly spaced arc-length positions (both ends
included) are chosen. Fin1 is the fastest design, FinN the most efficient (the paper's Fin1 is
its fastest fin). With N = 1 the design at mid arc length is chosen.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fin_designer.design import FinDesign
from fin_designer.errors import InputError, StudyError
from fin_designer.optimize.front import combined_front
from fin_designer.solutions import NamedSolution, SolutionSet, save_solutions

PREDICTED = ("speed_m_s", "efficiency", "power_W", "effective_power_W", "thrust_N", "heading_drift_rad",
             "max_joint_angle_rad")


def spread_indices(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` distinct rows of an ordered polyline ``points`` (n, 2), evenly spaced
    in arc length after scaling each column to [0, 1]."""
    span = np.ptp(points, axis=0)
    scaled = (points - points.min(axis=0)) / np.where(span > 0, span, 1.0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(scaled, axis=0), axis=1))])
    targets = np.linspace(0.0, s[-1], count) if count > 1 else np.array([s[-1] / 2])
    chosen: list[int] = []
    for t in targets:
        for i in np.argsort(np.abs(s - t), kind="stable"):
            if i not in chosen:
                chosen.append(int(i))
                break
    return np.array(sorted(chosen))


def select_solutions(study_dir, count: int = 4, out=None, min_speed_m_s: float | None = None) -> tuple[SolutionSet, Path]:
    """Pick ``count`` designs from the study's combined front, write them (default
    ``<study>/solutions.toml``) and return (the solutions, the path written).

    min_speed_m_s : only the part of the front at least this fast, m/s (e.g. to leave out the slow
        end, where docs/study.md explains the model is least trustworthy); None keeps it all.
    """
    if count < 1:
        raise InputError(f"count must be >= 1, got {count}")
    front = combined_front(study_dir)
    c = front.columns
    keep = np.arange(len(front))
    if min_speed_m_s is not None:
        keep = keep[c["speed_m_s"] >= min_speed_m_s]
    if len(keep) < count:
        part = "" if min_speed_m_s is None else f" at >= {min_speed_m_s * 100:g} cm/s"
        raise StudyError(f"the front of {study_dir} has only {len(keep)} designs{part}, fewer than --count {count}; "
                         "ask for fewer, lower --min-speed or run more generations")
    idx = keep[spread_indices(np.column_stack([c["speed_m_s"][keep], c["efficiency"][keep]]), count)]
    sols = []
    for k, i in enumerate(idx, 1):
        predicted = {p: float(c[p][i]) for p in PREDICTED if np.isfinite(c[p][i])}
        sols.append(NamedSolution(f"Fin{k}", FinDesign.from_genes(front.genes[i]), predicted))
    out = Path(out) if out is not None else front.study_dir / "solutions.toml"
    source = str(front.study_dir)
    result = SolutionSet(tuple(sols), source, out)
    save_solutions(out, result, source=source, header=(
        f"fin-designer named solutions (SI units), picked by `fin-designer select` from {source}:\n"
        "evenly spread in arc length along the normalised combined front"
        + ("" if min_speed_m_s is None else f" at speeds >= {min_speed_m_s * 100:g} cm/s") + "; Fin1 fastest."))
    return result, out
