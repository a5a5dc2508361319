"""Readability checks of rendered matplotlib figures, shared by the figure tests.

Each check renders the figure (Agg) and compares window extents in display pixels, so a test
fails when labels collide or a legend covers a marker, whatever the data.
"""

from __future__ import annotations

from functools import partial
from itertools import combinations
from pathlib import Path
from types import SimpleNamespace

import numpy as np


def _renderer(fig):
    if not hasattr(fig.canvas, "get_renderer"):  # a bare matplotlib.figure.Figure (no pyplot)
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def tick_labels(fig):
    """(text, bbox) of every tick label ``fig`` draws: visible, non-empty, at a tick inside its
    axis' view interval (matplotlib keeps labels for ticks outside it, which it does not draw);
    every axes, colour bars too."""
    r = _renderer(fig)
    out = []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            eps = 1e-9 * max(abs(lo), abs(hi), 1e-300)
            for tick, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs()):
                if not (lo - eps <= loc <= hi + eps):
                    continue
                for label in (tick.label1, tick.label2):
                    if label.get_visible() and label.get_text().strip():
                        bb = label.get_window_extent(r)
                        if bb.width > 0 and bb.height > 0:
                            out.append((label.get_text(), bb))
    return out


def overlapping_tick_labels(fig, pad_px: float = 0.0):
    """Pairs of tick-label texts whose boxes overlap (grown by ``pad_px`` each side)."""
    labels = tick_labels(fig)
    bad = []
    for (ta, a), (tb, b) in combinations(labels, 2):
        if (a.x0 - pad_px < b.x1 + pad_px and b.x0 - pad_px < a.x1 + pad_px
                and a.y0 - pad_px < b.y1 + pad_px and b.y0 - pad_px < a.y1 + pad_px):
            bad.append((ta, tb))
    return bad


def legend_boxes(fig):
    r = _renderer(fig)
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    return [lg.get_window_extent(r) for lg in legends]


def display_points(ax, xy):
    return ax.transData.transform(np.asarray(xy, float).reshape(-1, 2))


def covered(boxes, points_px, radius_px: float = 0.0):
    """Indices of the display points inside any of ``boxes`` (a point is its marker of ``radius_px``)."""
    hit = []
    for i, (x, y) in enumerate(points_px):
        if any(b.x0 < x + radius_px and x - radius_px < b.x1 and b.y0 < y + radius_px and y - radius_px < b.y1
               for b in boxes):
            hit.append(i)
    return hit


class _ShippedFront(SimpleNamespace):
    def __len__(self) -> int:
        return len(self.columns["speed_m_s"])


def shipped_front(name: str):
    """A stand-in for :class:`fin_designer.optimize.front.Front` from a shipped study's front.csv
    (the shipped studies have no study.sqlite): what Figs. 7, 9 and 10 read."""
    from fin_designer import paths
    from fin_designer.design import GENE_LOWER, GENE_UPPER
    from fin_designer.genome import Layout
    from fin_designer.stiffness import gene_axes
    from fin_designer.optimize.problem import objectives_of
    from fin_designer.optimize.study_files import read_front_csv
    from fin_designer.optimize.solutions import load_solutions

    study = Path(paths.project_root()) / "studies" / name
    cols, _ = read_front_csv(study / "front.csv")
    layout = Layout.of_names(cols)
    gene_names = layout.names
    # the figures ask the study's stiffness strategy for their axes (its layout's: they need no cores)
    problem = SimpleNamespace(lower=tuple(GENE_LOWER), upper=tuple(GENE_UPPER),
                              stiffness=SimpleNamespace(layout=layout, gene_axes=partial(gene_axes, layout)))
    front = _ShippedFront(columns=cols, objectives=objectives_of(("speed", "efficiency")),
                            settings=SimpleNamespace(problem=problem),
                            genes=np.column_stack([cols[g] for g in gene_names]), feasible_all=cols)
    return front, load_solutions(study / "solutions.toml")
