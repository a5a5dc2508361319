"""Compare two studies' fronts: does a graded core pay against the uniform one (docs/study.md
"Does grading pay?").

Read from each study's ``front.csv`` and ``guidelines.json`` (what ``fin-designer front`` writes
and what ``studies/`` ships, so it works from a fresh clone without the stores). Both studies
must optimise speed and efficiency. For each:

* the front's hypervolume in (speed, efficiency) against the point of a fin that does not work
  (0 m/s, 0 efficiency), m/s: the study's own measure (:func:`fin_designer.optimize.state.hypervolume`);
* the top speed: every front design meets the power limit, so the front's fastest is the top
  speed at the limit;
* the best efficiency at or above ``min_speed_m_s`` (5 cm/s by default);
* the power limit (they must agree, or the comparison says so);
* a graded study's gradient (:meth:`fin_designer.stiffness.GradedCores.front_summary`).

The figure draws both fronts on one pair of axes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fin_designer.errors import StudyError
from fin_designer.genome import Layout
from fin_designer.stiffness import strategy_class

#: the speed above which the best efficiency is compared, m/s (the issue's 5 cm/s)
DEFAULT_COMPARE_SPEED_M_S = 0.05


def front_hypervolume(speed_m_s, efficiency) -> float:
    """Hypervolume of (speed, efficiency) points, both maximised, against (0, 0), m/s."""
    from fin_designer.optimize.pymoo_adapter import hypervolume_indicator

    F = -np.column_stack([np.asarray(speed_m_s, float), np.asarray(efficiency, float)])
    F = F[np.all(np.isfinite(F), axis=1) & np.all(F < 0, axis=1)]
    return hypervolume_indicator(F, np.zeros(2)) if len(F) else 0.0


def summarise(study, min_speed_m_s: float = DEFAULT_COMPARE_SPEED_M_S) -> dict:
    """The comparison numbers of one study (a :class:`fin_designer.optimize.study_files.StudyFiles`), SI."""
    from fin_designer.optimize.study_files import max_power_W

    f = study.front
    objectives = (study.guidelines.get("objectives") or {})
    if objectives and not {"speed", "efficiency"} <= set(objectives):
        raise StudyError(f"{study.study_dir} optimises {', '.join(objectives)}, not speed and efficiency; "
                         "compare studies of speed and efficiency")
    speed, eff = f["speed_m_s"], f["efficiency"]
    if not np.any(np.isfinite(speed) & np.isfinite(eff)):  # every result NaN (an evaluator left them out)
        raise StudyError(f"{study.study_dir}: no design of its front.csv has a finite speed and efficiency "
                         f"({len(speed)} rows, all NaN), so there is no front to compare; rewrite it with "
                         f"`fin-designer front {study.study_dir}`, or compare a study of speed and efficiency")
    fast = speed >= min_speed_m_s
    limit, _ = max_power_W(study, None)
    stiffness = study.guidelines.get("stiffness") or {}
    kind = strategy_class(Layout.of_names(f))
    out = {"study": str(study.study_dir), "stiffness": kind.kind,
           "description": stiffness.get("description"), "n_front": int(len(speed)),
           "hypervolume_m_s": front_hypervolume(speed, eff),
           "top_speed_m_s": float(np.nanmax(speed)),
           "efficiency_at_top_speed": float(eff[int(np.nanargmax(speed))]),
           "power_at_top_speed_W": float(f["power_W"][int(np.nanargmax(speed))]),
           "min_speed_m_s": min_speed_m_s,
           "best_efficiency_above_min_speed": float(np.nanmax(eff[fast])) if fast.any() else None,
           "max_power_W": limit, "generations_done": study.guidelines.get("generations_done")}
    out.update({k: stiffness.get(k) for k in kind.compared})  # a graded study's gradient
    return out


def compare_studies(first, second, min_speed_m_s: float = DEFAULT_COMPARE_SPEED_M_S) -> dict:
    """The numbers of two study directories side by side, and their ratios (second / first)."""
    from fin_designer.optimize.study_files import read_study

    return _compare(read_study(first), read_study(second), min_speed_m_s)


def _compare(first, second, min_speed_m_s: float) -> dict:
    """:func:`compare_studies` of two read studies (:class:`fin_designer.optimize.study_files.StudyFiles`)."""
    a, b = summarise(first, min_speed_m_s), summarise(second, min_speed_m_s)
    notes = []
    if a["max_power_W"] is not None and b["max_power_W"] is not None \
            and not np.isclose(a["max_power_W"], b["max_power_W"], rtol=1e-9):
        notes.append(f"the power limits differ ({a['max_power_W'] * 1e3:.4g} and {b['max_power_W'] * 1e3:.4g} mW): "
                     "the fronts are not comparable")

    def ratio(key):
        x, y = a.get(key), b.get(key)
        return None if x in (None, 0) or y is None else y / x

    return {"studies": [a, b], "hypervolume_ratio": ratio("hypervolume_m_s"),
            "top_speed_ratio": ratio("top_speed_m_s"),
            "best_efficiency_ratio": ratio("best_efficiency_above_min_speed"), "notes": notes}


def comparison_figure(studies, summaries, path: Path) -> Path:
    """Both read studies' fronts (speed against efficiency) on one pair of axes, PNG; ``summaries``
    are their :func:`summarise` numbers (for the legend)."""
    from fin_designer.optimize.figures import _axes, _figure, _save  # the study figures' set-up and writer
    from fin_designer.ownership import COMPARE_FIGURE

    plt, fig, (ax,) = _figure(figsize=(6.0, 4.2))
    for k, (s, num) in enumerate(zip(studies, summaries)):
        order = np.argsort(s.front["speed_m_s"])
        ax.plot(s.front["speed_m_s"][order] * 100, s.front["efficiency"][order] * 100, "o-", ms=2.5, lw=0.8,
                color=f"C{k}", label=f"{num['stiffness']} ({Path(s.study_dir).name}): {num['n_front']} designs, "
                                     f"HV {num['hypervolume_m_s'] * 1e3:.3f} mm/s")
    _axes(ax, "speed (cm/s)", "efficiency (%)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Combined fronts: uniform and graded cores")
    return _save(plt, fig, path, COMPARE_FIGURE)


def compare_and_draw(first, second, figure=None, min_speed_m_s: float = DEFAULT_COMPARE_SPEED_M_S,
                     force: bool = False) -> dict:
    """:func:`compare_studies`, and with ``figure`` (a .png path) :func:`comparison_figure`
    written there (a file fin-designer wrote, or ``force``; never a study's own files). Each
    study is read once."""
    from fin_designer.optimize.study_files import read_study

    if figure is not None:
        from fin_designer.optimize.store import study_inputs
        from fin_designer.ownership import COMPARE_FIGURE, Outputs

        figure = Path(figure)
        if figure.suffix.lower() != ".png":
            raise StudyError(f"--figure {figure} must end in .png")
        read = [Path(s) / n for s in (first, second) for n in ("front.csv", "guidelines.json", "solutions.toml")]
        Outputs((*study_inputs(first), *study_inputs(second), *read), force).file(figure, COMPARE_FIGURE, "--figure")
    studies = (read_study(first), read_study(second))
    result = _compare(*studies, min_speed_m_s)
    if figure is not None:
        figure.parent.mkdir(parents=True, exist_ok=True)
        result["figure"] = str(comparison_figure(studies, result["studies"], figure))
    return result
