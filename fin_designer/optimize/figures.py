"""The paper's study figures (Figs. 7-10) with matplotlib (Agg), written atomically as PNG.

The objective axes follow the study's registered objectives (the first two:
:data:`fin_designer.optimize.problem.OBJECTIVES`), each labelled with its display name and unit
and scaled by its display factor; gene axes use :data:`fin_designer.design.GENE_LABELS`.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from fin_designer.design import DISPLAY_UNITS, N_GENES
from fin_designer.fileio import atomic_write_bytes
from fin_designer.ownership import figure_kind, figure_metadata
from fin_designer.stiffness import GradedCores, gene_axes

#: The output kind of Figs. 7-10 (fin_designer/ownership.py): recognised by its tag.
STUDY_FIGURE = figure_kind("study-figure", "a study figure")


def _figure(ncols: int = 1, figsize=None):
    """(pyplot, a new Agg figure, its row of ``ncols`` axes), 5 x 4 in per axes unless ``figsize``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=figsize or (5.0 * ncols, 4.0), squeeze=False)
    return plt, fig, axes[0]


def _save(plt, fig, path: Path, kind=None) -> Path:
    """Write ``fig`` as PNG atomically, tagged as a figure of ``kind`` (default a study's), and close it."""
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=150, metadata=figure_metadata(kind or STUDY_FIGURE))
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def _axes(ax, xlabel: str, ylabel: str) -> None:
    """Label the axes and draw a light grid."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


#: Directions a label may sit in from its marker (x, y signs), tried nearest the preferred one first.
DIRECTIONS = [(1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1)]


def first_clear(prefer, gaps, cost) -> tuple[float, tuple[int, int]]:
    """Where a label goes: the (gap, direction) of the first of :data:`DIRECTIONS` (nearest the
    (x, y) signs ``prefer`` first) and of ``gaps`` (nearest first) whose ``cost(gap, sx, sy)``
    is 0, else the cheapest one. Used by this module's and the report's Fig. 7."""
    order = sorted(DIRECTIONS, key=lambda d: -(d[0] * prefer[0] + d[1] * prefer[1]) / np.hypot(*d))
    best = None
    for gap in gaps:
        for sx, sy in order:
            bad = cost(gap, sx, sy)
            if best is None or bad < best[0]:
                best = (bad, gap, (sx, sy))
            if bad == 0:
                return best[1:]
    return best[1:]


def label_side(xo, yo, on_front: bool) -> tuple[int, int]:
    """The (x, y) signs of the side a named fin's label prefers on objective axes ``xo``, ``yo``:
    on the front the better-better quadrant holds no front design; off it, the worse-worse one."""
    s = 1 if on_front else -1
    return (s if xo.sense == "max" else -s, s if yo.sense == "max" else -s)


def fitted_range(values, margin: float = 0.05) -> list[float] | None:
    """An axis range holding every finite value with ``margin`` of the span (or of the value) either side."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not len(v):
        return None
    lo, hi = float(v.min()), float(v.max())
    pad = margin * (hi - lo) if hi > lo else margin * max(abs(lo), 1.0)
    return [lo - pad, hi + pad]


def place_labels(fig, ax, anchors, texts, avoid, prefer, avoid_radius_px, fontsize: float = 8):
    """Annotate each ``anchors[i]`` (data x, y) with ``texts[i]``, at the first of eight positions
    around it (nearest the direction ``prefer[i]`` first, then farther out) whose box lies inside
    the axes and covers no point of ``avoid`` ((m, 2) data, each a marker of
    ``avoid_radius_px[j]`` pixels) and no label placed before it. Call after the layout is final
    (axes position and limits). Returns the annotations."""
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    pts = ax.transData.transform(np.asarray(avoid, float).reshape(-1, 2)) if len(avoid) else np.zeros((0, 2))
    r = np.broadcast_to(np.asarray(avoid_radius_px, float), (len(pts),))
    boxes, out = [], []

    def conflicts(bb) -> int:
        inside = ((pts[:, 0] + r > bb.x0) & (pts[:, 0] - r < bb.x1) & (pts[:, 1] + r > bb.y0) & (pts[:, 1] - r < bb.y1))
        n = int(inside.sum()) + sum(bb.overlaps(b) for b in boxes)
        off = bb.x0 < frame.x0 or bb.x1 > frame.x1 or bb.y0 < frame.y0 or bb.y1 > frame.y1
        return n + (1000 if off else 0)

    def put(a, dist, sx, sy):
        a.set_position((sx * dist, sy * dist))
        a.set_horizontalalignment({1: "left", 0: "center", -1: "right"}[sx])
        a.set_verticalalignment({1: "bottom", 0: "center", -1: "top"}[sy])
        return a.get_window_extent(renderer)

    for (x, y), text, side in zip(anchors, texts, prefer):
        a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(0, 0), fontsize=fontsize)
        dist, (sx, sy) = first_clear(side, (7.0, 14.0, 24.0), lambda d, sx, sy: conflicts(put(a, d, sx, sy)))
        boxes.append(put(a, dist, sx, sy))
        out.append(a)
    return out


def draw_fig7(front, solutions=None, min_speed_m_s: float | None = None):
    """Fig. 7 as a matplotlib figure (see :func:`fig7_front`); returns (pyplot, figure). Its layout
    is final: the axes hold the front and the named fins (a 5 % margin), the legend sits below
    the axes, and each fin's label is placed clear of every marker and of the other labels."""
    plt, fig, (ax,) = _figure()
    c = front.columns
    xo, yo = front.objectives[:2]  # the study's first two
    fx, fy = c[xo.field] * xo.scale, c[yo.field] * yo.scale
    ax.plot(fx, fy, "o-", ms=4, lw=0.8, label="front")
    fins = []
    for k, sol in enumerate(() if solutions is None else solutions.solutions):
        v, e = sol.predicted.get(xo.field), sol.predicted.get(yo.field)
        if v is None or e is None or not (np.isfinite(v) and np.isfinite(e)):
            continue
        fins.append((sol.name, v * xo.scale, e * yo.scale, float(sol.predicted.get("front_distance", 0.0) or 0.0)))
        ax.plot(v * xo.scale, e * yo.scale, marker="*", ms=12, color=f"C{(k + 1) % 10}", ls="none", mec="k", mew=0.5)
    for values, setter in (([fx, [f[1] for f in fins]], ax.set_xlim), ([fy, [f[2] for f in fins]], ax.set_ylim)):
        r = fitted_range(np.concatenate(values))  # the axes hold the front and the named fins
        if r is not None:
            setter(*r)
    if min_speed_m_s and xo.field == "speed_m_s":
        cut = min_speed_m_s * xo.scale
        lo, hi = ax.get_xlim()
        text = f"min. speed of named fins ({cut:g} {xo.unit})"
        if lo <= cut <= hi:
            ax.axvline(cut, color="0.4", ls="--", lw=0.8, label=text)
            ax.set_xlim(lo, hi)
        else:  # off the axes: said in the legend, so the axes still fit the data
            ax.plot([], [], color="0.4", ls="--", lw=0.8,
                    label=text + (": the whole front is faster" if cut < lo else ": above the whole front"))
    ax.set_title(f"Combined Pareto front ({len(front)} designs)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8, frameon=False)
    _axes(ax, xo.label, yo.label)
    fig.tight_layout()
    if fins:
        prefer = [label_side(xo, yo, d <= 0) for *_, d in fins]
        px = fig.dpi / 72.0
        avoid = np.vstack([np.column_stack([fx, fy]), [(f[1], f[2]) for f in fins]])
        radius = np.concatenate([np.full(len(fx), 2.0 * px), np.full(len(fins), 6.0 * px)])
        place_labels(fig, ax, [(f[1], f[2]) for f in fins], [f[0] for f in fins], avoid, prefer, radius)
        fig.tight_layout()  # as _save does: the labels lie inside the axes, so nothing moves
    return plt, fig


def fig7_front(front, path: Path, solutions=None, min_speed_m_s: float | None = None) -> Path:
    """Fig. 7: the combined Pareto front in the study's first two objectives (speed vs
    efficiency by default), with the named fins (a SolutionSet) and, when speed is on the x
    axis, the minimum-speed cut of their selection marked when given."""
    plt, fig = draw_fig7(front, solutions, min_speed_m_s)
    return _save(plt, fig, path)


def fig8_all_feasible(front, path: Path) -> Path:
    """Fig. 8: every feasible design evaluated, the combined front highlighted."""
    plt, fig, (ax,) = _figure()
    a = front.feasible_all
    xo, yo = front.objectives[:2]  # the study's first two
    ax.scatter(a[xo.field] * xo.scale, a[yo.field] * yo.scale, s=2, c="0.7", rasterized=True, label="all feasible")
    ax.scatter(front.columns[xo.field] * xo.scale, front.columns[yo.field] * yo.scale, s=10, c="C3", label="front")
    ax.legend(loc="best")
    ax.set_title("All feasible solutions")
    _axes(ax, xo.label, yo.label)
    return _save(plt, fig, path)


def fig9_length(front, path: Path) -> Path:
    """Fig. 9: fin length against each objective, over the front."""
    objectives = front.objectives
    plt, fig, axes = _figure(len(objectives))
    c = front.columns
    L = DISPLAY_UNITS["length_m"]
    for ax, o in zip(axes, objectives):
        ax.scatter(L.show(c["length_m"]), c[o.field] * o.scale, s=10)
        ax.ticklabel_format(useOffset=False, style="plain")  # 15 cm reads 15, not "+7.5"
        _axes(ax, f"fin length {L.label}", o.label)
    fig.suptitle(f"Fin length against {' and '.join(o.display for o in objectives)} "
                 f"(combined front, {len(front)} designs)")
    return _save(plt, fig, path)


def _shade(front, plt, scaled: bool = False):
    """The study's first objective over the front: (objective, its values (in display units when
    ``scaled``), their span, each row's shade in [0, 1], the colour map)."""
    first = front.objectives[0]
    v = front.columns[first.field] * first.scale if scaled else front.columns[first.field]
    span = np.ptp(v) if len(v) else 0.0
    return first, v, span, (v - v.min()) / span if span > 0 else np.zeros_like(v), plt.get_cmap("viridis")


def fig10_parallel(front, path: Path) -> Path:
    """Fig. 10: parallel coordinates of the front's genes scaled to [0, 1] within their bounds,
    coloured by the study's first objective."""
    plt, fig, (ax,) = _figure()
    p = front.settings.problem
    genes, lo, hi, labels = gene_axes(p.stiffness.layout, front.genes, p.lower, p.upper)
    u = (genes - lo) / (hi - lo)
    first, speed, span, shade, cmap = _shade(front, plt)
    x = np.arange(u.shape[1])
    for row, s in zip(u, shade):
        ax.plot(x, row, color=cmap(s), lw=0.8, alpha=0.8)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    v_cm = speed * first.scale
    norm = Normalize(float(v_cm.min()), float(v_cm.max()) if span > 0 else float(v_cm.min()) + 1e-9) \
        if len(v_cm) else Normalize(0, 1)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label=first.label)
    # the unit on a line of its own, so seven axes' labels (a graded front) stay clear of each other
    ax.set_xticks(x, [label.replace(" (", "\n(") for label in labels], fontsize=8 if len(labels) > N_GENES else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("scaled gene (0 = lower bound, 1 = upper)")
    ax.set_title("Front genes within their bounds")
    return _save(plt, fig, path)


def fig_gradient(front, path: Path) -> Path:
    """A graded study's cores over its front: each fin's core layers from root to tip (left), and
    its root against its tip core coloured by the first objective (right; on the diagonal, uniform)."""
    plt, fig, (left, right) = _figure(2)
    p = front.settings.problem
    c = front.columns
    layers = np.column_stack([c[name] for name in p.stiffness.layout.layer_columns])
    n = layers.shape[1]
    first, v, _, shade, cmap = _shade(front, plt, scaled=True)
    seg = np.arange(1, n + 1)
    for row, s in zip(layers, shade):
        left.plot(seg, row, color=cmap(s), lw=0.8, alpha=0.6)
    left.set_xticks(seg)
    _axes(left, "segment (1 = root)", "core layers")
    sc = right.scatter(layers[:, 0], layers[:, -1], c=v, cmap=cmap, s=12)
    lim = [layers.min() - 1, layers.max() + 1] if len(layers) else [0, 1]
    right.plot(lim, lim, color="0.5", ls="--", lw=0.8, label="uniform")
    _axes(right, "root core layers", "tip core layers")
    right.legend(loc="best", fontsize=8)
    fig.colorbar(sc, ax=right, label=first.label)
    stiff_root = float(np.mean(layers[:, 0] > layers[:, -1])) if len(layers) else 0.0
    fig.suptitle(f"Graded cores over the front ({len(front)} designs; {100 * stiff_root:.0f} % stiffer at the root)")
    return _save(plt, fig, path)


#: The file of each figure :func:`write_figures` writes (a graded study adds :data:`GRADED_FIGURE`).
FIGURE_FILES = {"fig7": "fig7_front.png", "fig8": "fig8_all_feasible.png", "fig9": "fig9_length.png",
                "fig10": "fig10_parallel.png"}
GRADED_FIGURE = GradedCores.figures
#: The function that draws each figure but Fig. 7 (which marks the named fins), a strategy's own too.
DRAW = {"fig8": fig8_all_feasible, "fig9": fig9_length, "fig10": fig10_parallel, "gradient": fig_gradient}


def figure_files(front) -> dict[str, str]:
    """The figures :func:`write_figures` writes for ``front``'s study (its strategy's own too)."""
    return {**FIGURE_FILES, **front.settings.problem.stiffness.figures}


def write_figures(front, figures_dir: Path, solutions=None, min_speed_m_s: float | None = None) -> dict[str, Path]:
    """Write Figs. 7-10 into ``figures_dir`` (Fig. 7 marks ``solutions`` and the minimum-speed cut
    when given), and a graded study's cores (:func:`fig_gradient`); returns {name: path}."""
    figures_dir = Path(figures_dir)
    f = {k: figures_dir / v for k, v in figure_files(front).items()}
    out = {"fig7": fig7_front(front, f.pop("fig7"), solutions, min_speed_m_s)}
    return {**out, **{name: DRAW[name](front, path) for name, path in f.items()}}
