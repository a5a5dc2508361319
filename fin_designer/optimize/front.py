"""The combined Pareto front of a study and the design-guideline statistics of the paper.

Combined front (as the paper combines its replicates' fronts, section III-E): the non-dominated
set of the feasible designs in the *final populations* of all replicates. NSGA-II is elitist, so a
final population holds its replicate's front; designs that were dominated and dropped earlier
are not candidates. "All feasible" (Fig. 8) means every feasible design ever evaluated.
"""

from __future__ import annotations

import csv
import io
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_NAMES, gene_index
from fin_designer.errors import ExportError, StudyError
from fin_designer.evaluation import FIELDS
from fin_designer.fileio import atomic_write_bytes
from fin_designer.optimize.figures import STUDY_FIGURE, figure_files, write_figures
from fin_designer.optimize.problem import objectives_of
from fin_designer.optimize.solutions import DEFAULT_MIN_SPEED_M_S, solutions_of_study
from fin_designer.optimize.state import StudySettings, read_settings
from fin_designer.optimize.store import StudyStore, study_inputs
from fin_designer.ownership import Kind, Outputs, csv_header, json_keys
from fin_designer.robot import RobotProfile
from fin_designer.simulate.evaluate import METRIC_DISPLAY

FRONT_CSV = "front.csv"
GUIDELINES_JSON = "guidelines.json"
#: The output kinds of the two (fin_designer/ownership.py): front.csv by its header, guidelines.json by its keys.
FRONT_KIND = Kind("front-csv", "a front.csv", csv_header(required=("speed_m_s",), first=("id", "replicate", "generation")))
GUIDELINES_KIND = Kind("guidelines", "a guidelines.json", json_keys("n_front"))
NEAR_LIMIT = 0.95  # a design "sits at the power limit" above this fraction of MAX_POWER


@dataclass(frozen=True)
class Front:
    """The combined front, sorted by the study's first objective, best first. Arrays have shape
    (n,) or (n, 6) for genes.

    ``columns`` holds the stored individual columns (SI) of the front designs; ``feasible_all``
    those of every feasible design of the study (for Fig. 8).
    """

    study_dir: Path
    settings: StudySettings
    generations_done: int
    columns: dict[str, np.ndarray]
    feasible_all: dict[str, np.ndarray]
    robot_dict: dict | None  #: the study's stored robot profile (its meta table's ``robot``)

    def __len__(self) -> int:
        return len(self.columns["id"])

    @property
    def gene_names(self) -> tuple[str, ...]:
        """The study's genes: the columns of its genome layout."""
        return self.settings.problem.stiffness.layout.names

    @property
    def genes(self) -> np.ndarray:
        """(n, 6) genes, or (n, 6 + 2 (N - 1)) for a graded study."""
        return np.column_stack([self.columns[g] for g in self.gene_names])

    @property
    def robot(self):
        """The study's robot (:class:`fin_designer.robot.RobotProfile`), as the study swam it."""
        return RobotProfile(**self.robot_dict)

    @property
    def complete(self) -> bool:
        return self.generations_done >= self.settings.generations

    @property
    def objectives(self):
        """The study's registered objectives (:class:`fin_designer.optimize.problem.Objective`)."""
        return objectives_of(self.settings.problem.objectives)


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``F`` (minimisation); exact duplicates kept once."""
    from fin_designer.optimize.pymoo_adapter import first_front

    if len(F) == 0:
        return np.zeros(0, dtype=int)
    front = first_front(F)
    _, first = np.unique(F[front], axis=0, return_index=True)
    return np.sort(front[first])


def combined_front(study_dir) -> Front:
    """Read a study and return its combined front (see the module doc)."""
    study_dir = Path(study_dir)
    store = StudyStore.open(study_dir)
    try:
        settings = read_settings(store, study_dir)
        done = store.last_generation()
        if done < 0:
            raise StudyError(f"{study_dir} has no finished generation yet; run `fin-designer optimize --out "
                             f"{study_dir} --resume`")
        final_ids = store.final_population_ids()
        feas = store.individuals("WHERE feasible = 1")
        robot = store.meta().get("robot")
    finally:
        store.close()
    in_final = np.isin(feas["id"], final_ids)
    final = {k: v[in_final] for k, v in feas.items()}
    n_obj = len(settings.problem.objectives)
    F = np.column_stack([final[f"f{j + 1}"] for j in range(n_obj)]) if len(final["id"]) else np.zeros((0, n_obj))
    idx = non_dominated(F)
    idx = idx[np.argsort(F[idx, 0], kind="stable")]  # pymoo's F: the best of the first objective first
    return Front(study_dir, settings, done, {k: v[idx] for k, v in final.items()}, feas, robot)


def guidelines(front: Front) -> dict:
    """The paper's design-guideline numbers (section IV) from the front, in display units."""
    c = front.columns
    if len(front) == 0:
        return {"n_front": 0}
    ratio = c["length_m"] / c["height_m"]
    p = front.settings.problem

    def spread(gene):
        u = DISPLAY_UNITS[gene]
        values = u.show(c[gene])
        lo, hi = u.show(p.lower[gene_index(gene)]), u.show(p.upper[gene_index(gene)])
        q1, med, q3 = np.percentile(values, [25, 50, 75])
        return {"min": float(values.min()), "q1": float(q1), "median": float(med), "q3": float(q3),
                "max": float(values.max()), "bound_low": lo, "bound_high": hi,
                "median_position_in_bounds": float((med - lo) / (hi - lo))}

    def span(field):
        shown = c[field] * METRIC_DISPLAY[field][1]
        return {"min": float(np.nanmin(shown)), "max": float(np.nanmax(shown))}

    out = {
        "n_front": len(front), "complete": front.complete, "generations_done": front.generations_done,
        "front_source": "non-dominated feasible designs of all replicates' final populations",
        "objectives": {o.name: {"label": o.label, "sense": o.sense, **span(o.field)} for o in front.objectives},
        "speed_cm_s": span("speed_m_s"),
        "efficiency": {"min": float(np.nanmin(c["efficiency"])), "max": float(np.nanmax(c["efficiency"]))},
        "length_to_height": {"mean": float(ratio.mean()), "median": float(np.median(ratio)),
                             "min": float(ratio.min()), "max": float(ratio.max())},
    }
    out.update({DISPLAY_UNITS[g].column: spread(g) for g in GENE_NAMES})
    out["stiffness"] = p.stiffness.front_summary(c, front.genes)
    if p.max_power_W is not None:
        frac = c["power_W"] / p.max_power_W
        out["power"] = {"max_power_mW": p.max_power_W * 1e3, "fraction_of_limit_median": float(np.median(frac)),
                        "fraction_of_limit_min": float(frac.min()),
                        f"share_above_{NEAR_LIMIT:g}_of_limit": float(np.mean(frac > NEAR_LIMIT))}
    return out


def front_lines(front: Front, stats: dict) -> list[str]:
    """The front and its :func:`guidelines` as `fin-designer front` prints them (display units)."""
    out = []
    if not front.complete:
        out.append(f"note: the study stopped at generation {front.generations_done} of {front.settings.generations}")
    out.append(f"front        {stats['n_front']} designs")
    if stats["n_front"]:
        L, r = stats["length_cm"], stats["length_to_height"]
        out.append("objectives   " + "; ".join(f"{o['label']} {o['min']:.4g}-{o['max']:.4g} ({o['sense']})"
                                              for o in stats["objectives"].values()))
        out.append(f"length       {L['min']:.2f}-{L['max']:.2f} cm (median {L['median']:.2f}); "
                   f"L/d mean {r['mean']:.2f}, median {r['median']:.2f}")
        for gene in ("modulus_Pa", "amplitude_rad", "frequency_Hz", "damping_ratio"):
            label, g = DISPLAY_UNITS[gene].label, stats[DISPLAY_UNITS[gene].column]
            out.append(f"{label:<12} median {g['median']:.3g}, quartiles {g['q1']:.3g}-{g['q3']:.3g} "
                       f"(bounds {g['bound_low']:.3g}-{g['bound_high']:.3g})")
        if "power" in stats:
            p = stats["power"]
            share = [v for k, v in p.items() if k.startswith("share_above")][0]
            out.append(f"power        median {p['fraction_of_limit_median']:.2f} of MAX_POWER {p['max_power_mW']:.4g} mW; "
                       f"{share * 100:.0f} % of the front above 95 %")
    return out


def guidelines_si(front: Front) -> dict:
    """:func:`guidelines` in SI with the unit in every key (``front --json``): objectives keyed by
    their evaluator field (``speed_m_s``, ``efficiency`` as a fraction), genes by their SI names
    (``length_m``, ``modulus_Pa``), the power limit in W. ``median_position_in_bounds`` and the
    shares of the limit are fractions."""
    stats = guidelines(front)
    if not stats.get("n_front"):
        return stats
    c = front.columns
    out = {k: stats[k] for k in ("n_front", "complete", "generations_done", "front_source")}
    out["objectives"] = {o.field: {"objective": o.name, "sense": o.sense, "min": float(np.nanmin(c[o.field])),
                                   "max": float(np.nanmax(c[o.field]))} for o in front.objectives}
    for field in ("speed_m_s", "efficiency"):
        out[field] = {"min": float(np.nanmin(c[field])), "max": float(np.nanmax(c[field]))}
    out["length_to_height"] = stats["length_to_height"]
    for gene in GENE_NAMES:
        u, shown = DISPLAY_UNITS[gene], stats[DISPLAY_UNITS[gene].column]
        out[gene] = {k: (v if k == "median_position_in_bounds" else u.si(v)) for k, v in shown.items()}
    if "power" in stats:
        out["power"] = {"max_power_W": front.settings.problem.max_power_W,
                        **{k: v for k, v in stats["power"].items() if k != "max_power_mW"}}
    return out


def front_csv_text(front: Front) -> str:
    """front.csv: one row per front design, SI columns with units in their names; a printable-cores
    study adds ``core_layers`` (the printed core's layer count) after the genes; a graded study
    also its per-segment genes (``modulus_2_Pa`` ..) and ``core_layers_2`` .. ``core_layers_N``."""
    cores = front.settings.problem.stiffness.csv_layer_columns
    names = ("id", "replicate", "generation", *front.gene_names, *cores, *FIELDS)
    whole = {"id", "replicate", "generation", *cores}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for i in range(len(front)):
        w.writerow([int(front.columns[n][i]) if n in whole else repr(float(front.columns[n][i])) for n in names])
    return buf.getvalue()


def write_front_outputs(study_dir, figures_dir=None, solutions=None,
                        min_speed_m_s: float | None = None, force: bool = False) -> tuple[Front, dict, dict[str, Path]]:
    """Write front.csv and guidelines.json into the study and, with ``figures_dir``, Figs. 7-10,
    Fig. 7 marking ``solutions`` (a SolutionSet; default: the study's own solutions.toml when
    ``select`` has written one) and the minimum-speed cut. Returns (front, guideline numbers,
    {name: path written}).

    All or nothing: every output is checked (:class:`fin_designer.ownership.Outputs`; ``force``
    replaces files fin-designer did not write) and every figure drawn, in a temporary directory,
    before the first file is written; then each file is moved into place atomically."""
    front = combined_front(study_dir)
    stats = guidelines(front)
    outputs = Outputs(study_inputs(front.study_dir), force)
    staged = {"front_csv": (outputs.file(front.study_dir / FRONT_CSV, FRONT_KIND, "STUDY"),
                            front_csv_text(front).encode("utf-8")),
              "guidelines_json": (outputs.file(front.study_dir / GUIDELINES_JSON, GUIDELINES_KIND, "STUDY"),
                                  (json.dumps(stats, indent=2, allow_nan=False) + "\n").encode("utf-8"))}
    if figures_dir is not None:
        figures_dir = Path(figures_dir)
        for p in (figures_dir, *figures_dir.parents):
            if p.exists() and not p.is_dir():
                raise ExportError(f"--figures {figures_dir}: {p} is a file, not a directory; choose another --figures")
        for name in figure_files(front).values():
            outputs.file(figures_dir / name, STUDY_FIGURE, "--figures")
        if solutions is None and (front.study_dir / "solutions.toml").is_file():
            solutions = solutions_of_study(front.study_dir, "Figs. 7-10")
            min_speed_m_s = DEFAULT_MIN_SPEED_M_S if min_speed_m_s is None else min_speed_m_s
        with tempfile.TemporaryDirectory(prefix="fin-designer-figures-") as tmp:
            for key, path in write_figures(front, Path(tmp), solutions, min_speed_m_s).items():
                staged[key] = (figures_dir / path.name, path.read_bytes())
    return front, stats, {key: atomic_write_bytes(path, data) for key, (path, data) in staged.items()}
