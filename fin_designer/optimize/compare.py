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
from fin_designer.genome import HEIGHT, MODULUS, Layout
from fin_designer.optimize.figures import FIGURE_FILES, GRADED_FIGURE, STUDY_FIGURE, _axes, _figure, _save
from fin_designer.optimize.store import study_inputs
from fin_designer.optimize.study_files import max_power_W, read_study
from fin_designer.ownership import FIGURE_TAG, Kind, Outputs, tagged
from fin_designer.simulate.evaluate import shown
from fin_designer.stiffness import strategy_class

#: the speed above which the best efficiency is compared, m/s (the issue's 5 cm/s)
DEFAULT_COMPARE_SPEED_M_S = 0.05


def _compare_figure(path: Path) -> bool:
    """A comparison figure: tagged as one, or (written before it had its own tag) a study figure
    under a name `front` never writes, so `compare --figure` never replaces a study's own figure."""
    return tagged(f"{FIGURE_TAG}: compare-figure", whole=True)(path) or (
        Path(path).name not in {*FIGURE_FILES.values(), *GRADED_FIGURE.values()} and STUDY_FIGURE.recognise(path))


#: The figure `compare --figure` writes, as the ownership rule knows it (fin_designer/ownership.py).
COMPARE_FIGURE = Kind("compare-figure", "a comparison figure of `fin-designer compare`", _compare_figure)


def front_hypervolume(speed_m_s, efficiency) -> float:
    """Hypervolume of (speed, efficiency) points, both maximised, against (0, 0), m/s."""
    from fin_designer.optimize.pymoo_adapter import hypervolume_indicator

    F = -np.column_stack([np.asarray(speed_m_s, float), np.asarray(efficiency, float)])
    F = F[np.all(np.isfinite(F), axis=1) & np.all(F < 0, axis=1)]
    return hypervolume_indicator(F, np.zeros(2)) if len(F) else 0.0


def summarise(study, min_speed_m_s: float = DEFAULT_COMPARE_SPEED_M_S) -> dict:
    """The comparison numbers of one study (a :class:`fin_designer.optimize.study_files.StudyFiles`), SI."""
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
    layout = Layout.of_names(f)
    kind = strategy_class(layout)
    core = strategy_class(Layout(layout.n_segments) if layout.varies(MODULUS) else Layout())  # the stiffness alone
    planform = "taper" if layout.varies(HEIGHT) else "rectangle"
    out = {"study": str(study.study_dir), "stiffness": core.kind, "planform_kind": planform,
           "kind": core.kind if planform == "rectangle" else f"{core.kind}, {planform}",
           "description": stiffness.get("description"), "n_front": int(len(speed)),
           "hypervolume_m_s": front_hypervolume(speed, eff),
           "top_speed_m_s": float(np.nanmax(speed)),
           "efficiency_at_top_speed": float(eff[int(np.nanargmax(speed))]),
           "power_at_top_speed_W": float(f["power_W"][int(np.nanargmax(speed))]),
           "min_speed_m_s": min_speed_m_s,
           "best_efficiency_above_min_speed": float(np.nanmax(eff[fast])) if fast.any() else None,
           "max_power_W": limit, "generations_done": study.guidelines.get("generations_done")}
    out.update({k: stiffness.get(k) for k in {*core.compared, *kind.compared}})  # a gradient, a planform
    return out


def _compare(first, second, min_speed_m_s: float) -> dict:
    """The numbers of two read studies (:class:`fin_designer.optimize.study_files.StudyFiles`) side by
    side, and their ratios (second / first)."""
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
    plt, fig, (ax,) = _figure(figsize=(6.0, 4.2))
    for k, (s, num) in enumerate(zip(studies, summaries)):
        order = np.argsort(s.front["speed_m_s"])
        ax.plot(s.front["speed_m_s"][order] * 100, s.front["efficiency"][order] * 100, "o-", ms=2.5, lw=0.8,
                color=f"C{k}", label=f"{num['kind']} ({Path(s.study_dir).name}): {num['n_front']} designs, "
                                     f"HV {num['hypervolume_m_s'] * 1e3:.3f} mm/s")
    _axes(ax, "speed (cm/s)", "efficiency (%)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Combined fronts: {summaries[0]['kind']} and {summaries[1]['kind']}")
    return _save(plt, fig, path, COMPARE_FIGURE)


def compare_and_draw(first, second, figure=None, min_speed_m_s: float = DEFAULT_COMPARE_SPEED_M_S,
                     force: bool = False) -> dict:
    """The numbers of two study directories side by side, and their ratios (second / first)
    (:func:`_compare`); with ``figure`` (a .png path) :func:`comparison_figure`
    written there (a file fin-designer wrote, or ``force``; never a study's own files). Each
    study is read once."""
    if figure is not None:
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


def comparison_lines(result: dict) -> list[str]:
    """:func:`compare_and_draw`'s ``result`` as `fin-designer compare` prints it: one row per
    number, both studies and their ratio, then each graded study's gradient, the notes and the
    figure written."""
    out = []
    a, b = result["studies"]
    rows = [("study", a["study"], b["study"], ""),
            ("stiffness", a["stiffness"], b["stiffness"], ""),
            ("planform", a["planform_kind"], b["planform_kind"], ""),
            ("front designs", str(a["n_front"]), str(b["n_front"]), ""),
            ("hypervolume mm/s", f"{a['hypervolume_m_s'] * 1e3:.4f}", f"{b['hypervolume_m_s'] * 1e3:.4f}",
             _ratio(result["hypervolume_ratio"])),
            ("top speed cm/s", f"{a['top_speed_m_s'] * 100:.3f}", f"{b['top_speed_m_s'] * 100:.3f}",
             _ratio(result["top_speed_ratio"])),
            (f"best eff. >= {shown('speed_m_s', a['min_speed_m_s']):g} cm/s", pct(a["best_efficiency_above_min_speed"]),
             pct(b["best_efficiency_above_min_speed"]), _ratio(result["best_efficiency_ratio"]))]
    for label, x, y, r in rows:
        out.append(f"{label:<24} {x:<28} {y:<28} {r}")
    for s in (a, b):
        g = s.get("gradient")
        if g:
            out.append(f"gradient     {s['study']}: {g['share_stiffer_root'] * 100:.0f} % of the front stiffer at the "
                       f"root, {g['share_uniform'] * 100:.0f} % uniform, {g['share_stiffer_tip'] * 100:.0f} % stiffer at "
                       f"the tip; root {g['root_core_layers']['median']:.0f} layers, tip "
                       f"{g['tip_core_layers']['median']:.0f} (medians)")
        p = s.get("planform")
        if p:
            out.append(f"planform     {s['study']}: {p['share_expanding'] * 100:.0f} % of the front taller at the tip "
                       f"than at the root; median tip / root height {p['median_tip_to_root_height']:.3f}")
    for note in result["notes"]:
        out.append(f"note: {note}")
    if result.get("figure"):
        out.append(f"wrote        {result['figure']}")
    return out


def _ratio(r) -> str:
    return "" if r is None else f"x{r:.3f}"


def pct(v) -> str:
    """An efficiency as the comparison shows it (``compare`` and the report's section)."""
    return "-" if v is None else f"{v * 100:.2f} %"
