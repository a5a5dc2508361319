"""Issue 30 item 6: figures a reader can read.

Matplotlib figures are rendered (Agg) and checked in display pixels: no two tick labels overlap,
no legend or label covers a named fin's marker, Fig. 7's axes fit its data. The report's Plotly
charts are checked on their layout: titles start below the toolbar band, Fig. 6's fin labels sit
on rows of their own, Fig. 7's label boxes cover no named fin at the narrowest and widest width the
page gives the chart.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from figure_checks import (covered, display_points, legend_boxes, overlapping_tick_labels, shipped_front,
                           tick_labels)

STUDIES = ("paper", "graded")


def _close(fig):
    import matplotlib.pyplot as plt

    plt.close(fig)


def _fin_points(front, solutions):
    xo, yo = front.objectives[0], front.objectives[1]
    return np.array([(s.predicted[xo.field] * xo.scale, s.predicted[yo.field] * yo.scale) for s in solutions.solutions])


def _annotation_boxes(fig, ax):
    r = fig.canvas.get_renderer()
    return {t.get_text(): t.get_window_extent(r) for t in ax.texts}


# -- Fig. 7 (matplotlib) ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", STUDIES)
def test_fig7_of_a_shipped_study_keeps_its_named_fins_clear_and_fits_its_axes(name):
    from fin_designer.optimize import figures

    front, sols = shipped_front(name)
    plt, fig = figures.draw_fig7(front, sols, 0.02)
    try:
        ax = fig.axes[0]
        fig.canvas.draw()
        fins = _fin_points(front, sols)
        fins_px = display_points(ax, fins)
        star_px = 6.0 * fig.dpi / 72.0
        assert not covered(legend_boxes(fig), fins_px, star_px), "the legend covers a named fin"
        labels = _annotation_boxes(fig, ax)
        assert set(labels) == {s.name for s in sols.solutions}
        for text, box in labels.items():  # no fin's label on any fin's marker (its own included)
            assert not covered([box], fins_px, star_px), f"{text}'s label covers a named fin"
            frame = ax.get_window_extent(fig.canvas.get_renderer())
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
        for a, b in itertools.combinations(labels.values(), 2):
            assert not a.overlaps(b)
        # the axes fit the data: every front design and fin inside, with at most a 10 % margin
        c = front.columns
        x = np.r_[c["speed_m_s"] * 100, fins[:, 0]]
        y = np.r_[c["efficiency"] * 100, fins[:, 1]]
        for (lo, hi), v in ((ax.get_xlim(), x), (ax.get_ylim(), y)):
            span = v.max() - v.min()
            assert lo < v.min() and v.max() < hi
            assert v.min() - lo <= 0.10 * span and hi - v.max() <= 0.10 * span
        assert not overlapping_tick_labels(fig)
    finally:
        _close(fig)


def test_fig7_says_the_cut_when_it_lies_off_the_data_instead_of_stretching_the_axes():
    from fin_designer.optimize import figures

    front, sols = shipped_front("paper")  # the front starts at 3.5 cm/s, the cut is at 2
    plt, fig = figures.draw_fig7(front, sols, 0.02)
    try:
        ax = fig.axes[0]
        assert ax.get_xlim()[0] > 3.0
        assert any("whole front is faster" in t.get_text() for t in ax.get_legend().get_texts())
    finally:
        _close(fig)
    plt, fig = figures.draw_fig7(front, sols, 0.045)  # a cut inside the data is drawn
    try:
        ax = fig.axes[0]
        assert ax.get_xlim()[0] < 4.5 < ax.get_xlim()[1]
        assert any(np.allclose(line.get_xdata(), 4.5) for line in ax.get_lines())
    finally:
        _close(fig)


def test_fig7_labels_move_off_a_crowded_marker():
    """Two fins one label-width apart on a horizontal front: the first label, on its preferred
    side, would cover the second fin; it is moved."""
    from fin_designer.optimize import figures

    front, sols = shipped_front("paper")
    xo, yo = front.objectives[0], front.objectives[1]
    first = sols.solutions[0]
    twin = dataclasses.replace(first, name="Twin", predicted={**first.predicted,
                                                              xo.field: first.predicted[xo.field] + 0.0012,
                                                              yo.field: first.predicted[yo.field] + 0.0002})
    crowded = dataclasses.replace(sols, solutions=(first, twin))
    plt, fig = figures.draw_fig7(front, crowded, None)
    try:
        ax = fig.axes[0]
        fig.canvas.draw()
        pts = display_points(ax, _fin_points(front, crowded))
        for text, box in _annotation_boxes(fig, ax).items():
            assert not covered([box], pts, 6.0 * fig.dpi / 72.0), text
    finally:
        _close(fig)


# -- Figs. 9, 10 (matplotlib) ----------------------------------------------------------------------
@pytest.mark.parametrize("name", STUDIES)
def test_fig9_and_fig10_tick_labels_do_not_overlap(name, monkeypatch, tmp_path):
    from fin_designer.optimize import figures

    front, _ = shipped_front(name)
    drawn = {}

    def keep(plt, fig, path):
        fig.tight_layout()
        drawn[Path(path).stem] = fig
        return path

    monkeypatch.setattr(figures, "_save", keep)
    figures.fig9_length(front, tmp_path / "fig9.png")
    figures.fig10_parallel(front, tmp_path / "fig10.png")
    for stem, fig in drawn.items():
        try:
            assert len(tick_labels(fig)) >= 6, stem
            assert not overlapping_tick_labels(fig), (stem, overlapping_tick_labels(fig))
        finally:
            _close(fig)
    assert set(drawn) == {"fig9", "fig10"}


# -- the swim plot ---------------------------------------------------------------------------------
def _synthetic_swim(direction_deg: float):
    """What draw_swim reads of a swim, for a straight 5 cm/s path at ``direction_deg``."""
    from fin_designer.design import FinDesign
    from fin_designer.simulate.result import SwimSeries
    from fin_designer.simulate.settings import SwimSettings

    t = np.linspace(0.0, 10.0, 2001)
    a = np.radians(direction_deg)
    s = 0.05 * t
    wobble = 0.002 * np.sin(2 * np.pi * 1.1 * t)
    x, y = s * np.cos(a) - wobble * np.sin(a), s * np.sin(a) + wobble * np.cos(a)
    q = np.column_stack([0.1 * np.sin(2 * np.pi * 1.1 * t - k) / (k + 1) for k in range(5)])
    series = SwimSeries(t_s=t, x_m=x, y_m=y, psi_rad=a + 0.2 * np.sin(2 * np.pi * 1.1 * t), q_rad=q,
                        power_W=2e-3 * np.sin(2 * np.pi * 2.2 * t), thrust_N=np.zeros_like(t),
                        shaft_power_W=2e-3 * np.sin(2 * np.pi * 2.2 * t) ** 2)
    return SimpleNamespace(series=series, settings=SwimSettings(), valid=True, failure=None, speed_m_s=0.05,
                           efficiency=0.24, design=FinDesign(0.112, 1.134, 0.15, 0.05, 0.152e9, 0.0315))


@pytest.mark.parametrize("direction_deg", [0.0, 35.0, 60.0, 88.0, -75.0])
def test_swim_plot_tick_labels_do_not_overlap_whichever_way_the_fish_swims(direction_deg):
    """A path mostly along y squeezed the trajectory's box to a sliver (equal aspect by shrinking
    the box) and its x tick labels ran into each other."""
    from fin_designer.simulate.plot import draw_swim

    fig = draw_swim(_synthetic_swim(direction_deg))
    try:
        traj = fig.axes[0]
        fig.canvas.draw()
        frame = traj.get_window_extent(fig.canvas.get_renderer())
        assert frame.width > 0.3 * fig.bbox.width and frame.height > 0.3 * fig.bbox.height
        assert not overlapping_tick_labels(fig), overlapping_tick_labels(fig)
    finally:
        _close(fig)


# -- the report's Plotly charts --------------------------------------------------------------------
def _report_inputs(name):
    from fin_designer import paths
    from fin_designer.optimize import study_files as data
    from fin_designer.report import _match_named
    from fin_designer.optimize.solutions import load_solutions

    study_dir = Path(paths.project_root()) / "studies" / name
    study = data.read_study(study_dir)
    sols = load_solutions(study_dir / "solutions.toml")
    cols, named, _ = _match_named(study, sols)
    distance = {s.name: float(s.predicted.get("front_distance", 0.0)) for s in sols.solutions}
    return study, cols, named, distance


def _report_figures(name):
    from fin_designer.calibration.model import load_calibration
    from fin_designer.design import GENE_LOWER, GENE_UPPER
    from fin_designer.report import figures

    study, cols, named, distance = _report_inputs(name)
    n = len(study.front["speed_m_s"])
    cal = load_calibration()  # the shipped calibration
    cores = {k: (0.42 + 0.03 * j, 0.1 + 0.02 * j) for j, k in enumerate(named)}
    return {"fig7": figures.fig_front(cols, named, 2.66e-3, 0.02, n_front=n, distance=distance),
            "fig8": figures.fig_feasible(study.front, study.cloud),
            "power": figures.fig_power(study.front, study.cloud, 2.66e-3),
            "fig9": figures.fig9_length(study.front),
            "fig10": figures.fig10_parallel(study.front, GENE_LOWER, GENE_UPPER),
            "fig6": figures.fig6_calibration(cal, cores),
            "compare": figures.fig_compare((study.front, study.front), ("a", "b"))}


@pytest.mark.parametrize("name", STUDIES)
def test_report_titles_start_below_the_toolbar(name):
    from fin_designer.report import figures

    for key, fig in _report_figures(name).items():
        layout = fig.layout
        title = layout.title
        lines = 1 + title.text.count("<br>")
        assert title.yref == "container" and title.y == 1.0 and title.yanchor == "top", key
        assert title.pad.t >= figures.TOOLBAR_PX, key  # the toolbar's band is above the title
        assert title.xanchor == "left" and title.x == 0.0, key
        assert layout.margin.t >= title.pad.t + lines * figures.TITLE_LINE_PX, key  # the plot below it
        assert layout.modebar.orientation in (None, "h"), key


def test_report_fig6_fin_labels_each_have_a_row():
    """Fins on neighbouring cores (a layer, 30 um, apart) had their labels on one line, on top of
    each other; each core's label now has a row of its own."""
    from fin_designer.calibration.model import load_calibration
    from fin_designer.report import figures

    cores = {"Fin1": (0.45, 0.125), "Fin2": (0.48, 0.152), "Fin3": (0.45, 0.125), "Fin4": (0.42, 0.102)}
    fig = figures.fig6_calibration(load_calibration(), cores)
    notes = [a for a in fig.layout.annotations]
    assert sorted(a.text for a in notes) == ["Fin1, Fin3", "Fin2", "Fin4"]
    rows = sorted(a.ay for a in notes)
    assert all(abs(b - a) >= figures.FIG6_ROW_PX for a, b in zip(rows, rows[1:]))
    assert figures.FIG6_ROW_PX >= 16  # taller than a 12 px line
    assert not any(t.mode and "text" in t.mode for t in fig.data)  # no text drawn beside the markers


@pytest.mark.parametrize("name", STUDIES)
def test_report_fig7_label_boxes_cover_no_named_fin_and_the_axes_fit(name):
    from fin_designer.report import figures

    study, cols, named, distance = _report_inputs(name)
    n = len(study.front["speed_m_s"])
    fig = figures.fig_front(cols, named, 2.66e-3, 0.02, n_front=n, distance=distance)
    xr, yr = list(fig.layout.xaxis.range), list(fig.layout.yaxis.range)
    x, y = cols["speed_m_s"] * 100, cols["efficiency"] * 100
    for (lo, hi), v in ((xr, x), (yr, y)):
        span = v.max() - v.min()
        assert lo < v.min() and v.max() < hi and v.min() - lo <= 0.1 * span and hi - v.max() <= 0.1 * span
    assert not fig.layout.shapes  # the 2 cm/s cut lies left of the data: not drawn, said in the subtitle
    assert "the whole front" in fig.layout.title.text
    fins = [a for a in fig.layout.annotations if a.showarrow]
    assert len(fins) == len(named)
    rows = list(named.values())
    for width in figures.FRONT_PLOT_PX["widths"]:
        mx, my = figures.marker_px(x[rows], y[rows], xr, yr, width)
        boxes = [figures.label_box_px(a.x, a.y, a.ax, a.ay, a.text, xr, yr, width) for a in fins]
        for (x0, y0, x1, y1), a in zip(boxes, fins):
            inside = (mx + 7 > x0) & (mx - 7 < x1) & (my + 7 > y0) & (my - 7 < y1)
            assert not inside.any(), (width, a.text)
        for i, j in itertools.combinations(range(len(boxes)), 2):
            a, b = boxes[i], boxes[j]
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (width, fins[i].text, fins[j].text)


def test_report_fig7_draws_a_cut_that_lies_inside_the_data():
    from fin_designer.report import figures

    study, cols, named, distance = _report_inputs("paper")
    fig = figures.fig_front(cols, named, 2.66e-3, 0.045, n_front=len(study.front["speed_m_s"]), distance=distance)
    assert [s.x0 for s in fig.layout.shapes] == [pytest.approx(4.5)]
    cut = [a for a in fig.layout.annotations if "named fins only" in (a.text or "")]
    assert cut and cut[0].yref == "paper" and cut[0].y == 1.0  # above the plot, off the y ticks


# -- Fig. 6 of `calibrate --plot` (matplotlib) -------------------------------------------------------
def test_calibration_fig6_tick_labels_do_not_overlap(monkeypatch, tmp_path):
    from fin_designer import paths
    from fin_designer.calibration import plot
    from fin_designer.calibration.run import calibrate_file

    drawn = []
    real = plot.draw_fig6

    def keep(*a, **k):
        drawn.append(real(*a, **k))
        return drawn[-1]

    monkeypatch.setattr(plot, "draw_fig6", keep)
    calibrate_file(Path(paths.project_root()) / "data" / "loadcell.csv", plot=tmp_path / "fig6.png", write=False)
    (fig,) = drawn
    assert len(fig.axes) == 2  # the example data has ring-down data: the damping panel too
    assert len(tick_labels(fig)) >= 10
    assert not overlapping_tick_labels(fig), overlapping_tick_labels(fig)
