"""The paper's study figures (Figs. 7-10) with matplotlib (Agg), written atomically as PNG.

The objective axes follow the study's registered objectives (the first two:
:data:`fin_designer.optimize.problem.OBJECTIVES`), each labelled with its display name and unit
and scaled by its display factor; gene axes use :data:`fin_designer.design.GENE_LABELS`.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_LABELS, GENE_NAMES
from fin_designer.fileio import atomic_write_bytes


def _figure(ncols: int = 1):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(5.0 * ncols, 4.0), squeeze=False)
    return plt, fig, axes[0]


def _save(plt, fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.tight_layout()
    from fin_designer.ownership import STUDY_FIGURE, figure_metadata

    fig.savefig(buf, format="png", dpi=150, metadata=figure_metadata(STUDY_FIGURE))
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def _axes_objectives(front):
    """The two objectives drawn on the x and y axes: the study's first two."""
    return front.objectives[0], front.objectives[1]


def _objective_axes(ax, x, y):
    ax.set_xlabel(x.label)
    ax.set_ylabel(y.label)
    ax.grid(alpha=0.3)


def fig7_front(front, path: Path, solutions=None, min_speed_m_s: float | None = None) -> Path:
    """Fig. 7: the combined Pareto front in the study's first two objectives (speed vs
    efficiency by default), with the named fins (a SolutionSet) and, when speed is on the x
    axis, the minimum-speed cut of their selection marked when given."""
    plt, fig, (ax,) = _figure()
    c = front.columns
    xo, yo = _axes_objectives(front)
    ax.plot(c[xo.field] * xo.scale, c[yo.field] * yo.scale, "o-", ms=4, lw=0.8, label="front")
    if min_speed_m_s and xo.field == "speed_m_s":
        ax.axvline(min_speed_m_s * xo.scale, color="0.4", ls="--", lw=0.8,
                   label=f"min. speed of named fins ({min_speed_m_s * xo.scale:g} {xo.unit})")
    for k, sol in enumerate(() if solutions is None else solutions.solutions):
        v, e = sol.predicted.get(xo.field), sol.predicted.get(yo.field)
        if v is None or e is None:
            continue
        ax.plot(v * xo.scale, e * yo.scale, marker="*", ms=12, color=f"C{(k + 1) % 10}", ls="none", mec="k", mew=0.5)
        ax.annotate(sol.name, (v * xo.scale, e * yo.scale), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_title(f"Combined Pareto front ({len(front)} designs)")
    ax.legend(loc="best", fontsize=8)
    _objective_axes(ax, xo, yo)
    return _save(plt, fig, path)


def fig8_all_feasible(front, path: Path) -> Path:
    """Fig. 8: every feasible design evaluated, the combined front highlighted."""
    plt, fig, (ax,) = _figure()
    a = front.feasible_all
    xo, yo = _axes_objectives(front)
    ax.scatter(a[xo.field] * xo.scale, a[yo.field] * yo.scale, s=2, c="0.7", rasterized=True, label="all feasible")
    ax.scatter(front.columns[xo.field] * xo.scale, front.columns[yo.field] * yo.scale, s=10, c="C3", label="front")
    ax.legend(loc="best")
    ax.set_title("All feasible solutions")
    _objective_axes(ax, xo, yo)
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
        ax.set_xlabel(f"fin length {L.label}")
        ax.set_ylabel(o.label)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fin length against {' and '.join(o.display for o in objectives)} "
                 f"(combined front, {len(front)} designs)")
    return _save(plt, fig, path)


def fig10_parallel(front, path: Path) -> Path:
    """Fig. 10: parallel coordinates of the front's genes scaled to [0, 1] within their bounds,
    coloured by the study's first objective."""
    plt, fig, (ax,) = _figure()
    p = front.settings.problem
    lo, hi = np.array(p.lower), np.array(p.upper)
    genes, labels = front.genes[:, :len(GENE_NAMES)], list(GENE_LABELS)
    if p.graded:  # the root's E in the modulus axis, the tip's beside it
        E = GENE_NAMES.index("modulus_Pa")
        tip = front.genes[:, len(GENE_NAMES) + p.graded_segments - 2]
        genes = np.column_stack([genes, tip])
        lo, hi = np.append(lo, lo[E]), np.append(hi, hi[E])
        labels[E] = "E root (GPa)"
        labels.append("E tip (GPa)")
    u = (genes - lo) / (hi - lo)
    first = front.objectives[0]
    speed = front.columns[first.field]
    span = np.ptp(speed) if len(speed) else 0.0
    shade = (speed - speed.min()) / span if span > 0 else np.zeros_like(speed)
    cmap = plt.get_cmap("viridis")
    x = np.arange(u.shape[1])
    for row, s in zip(u, shade):
        ax.plot(x, row, color=cmap(s), lw=0.8, alpha=0.8)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    v_cm = speed * first.scale
    norm = Normalize(float(v_cm.min()), float(v_cm.max()) if span > 0 else float(v_cm.min()) + 1e-9) \
        if len(v_cm) else Normalize(0, 1)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label=first.label)
    ax.set_xticks(x, labels, fontsize=8 if p.graded else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("scaled gene (0 = lower bound, 1 = upper)")
    ax.set_title("Front genes within their bounds")
    return _save(plt, fig, path)


def fig_gradient(front, path: Path) -> Path:
    """A graded study's cores over its front: each fin's core layers from root to tip (left), and
    its root against its tip core coloured by the first objective (right; on the diagonal, uniform)."""
    plt, fig, (left, right) = _figure(2)
    p = front.settings.problem
    n = p.graded_segments
    c = front.columns
    layers = np.column_stack([c["core_layers"]] + [c[f"core_layers_{i}"] for i in range(2, n + 1)])
    first = front.objectives[0]
    v = c[first.field] * first.scale
    span = np.ptp(v) if len(v) else 0.0
    shade = (v - v.min()) / span if span > 0 else np.zeros_like(v)
    cmap = plt.get_cmap("viridis")
    seg = np.arange(1, n + 1)
    for row, s in zip(layers, shade):
        left.plot(seg, row, color=cmap(s), lw=0.8, alpha=0.6)
    left.set_xticks(seg)
    left.set_xlabel("segment (1 = root)")
    left.set_ylabel("core layers")
    left.grid(alpha=0.3)
    sc = right.scatter(layers[:, 0], layers[:, -1], c=v, cmap=cmap, s=12)
    lim = [min(layers.min(), layers.min()) - 1, layers.max() + 1] if len(layers) else [0, 1]
    right.plot(lim, lim, color="0.5", ls="--", lw=0.8, label="uniform")
    right.set_xlabel("root core layers")
    right.set_ylabel("tip core layers")
    right.legend(loc="best", fontsize=8)
    right.grid(alpha=0.3)
    fig.colorbar(sc, ax=right, label=first.label)
    stiff_root = float(np.mean(layers[:, 0] > layers[:, -1])) if len(layers) else 0.0
    fig.suptitle(f"Graded cores over the front ({len(front)} designs; {100 * stiff_root:.0f} % stiffer at the root)")
    return _save(plt, fig, path)


#: The file of each figure :func:`write_figures` writes (a graded study adds :data:`GRADED_FIGURE`).
FIGURE_FILES = {"fig7": "fig7_front.png", "fig8": "fig8_all_feasible.png", "fig9": "fig9_length.png",
                "fig10": "fig10_parallel.png"}
GRADED_FIGURE = {"gradient": "gradient.png"}


def figure_files(front) -> dict[str, str]:
    """The figures :func:`write_figures` writes for ``front``'s study."""
    return {**FIGURE_FILES, **(GRADED_FIGURE if front.settings.problem.graded else {})}


def write_figures(front, figures_dir: Path, solutions=None, min_speed_m_s: float | None = None) -> dict[str, Path]:
    """Write Figs. 7-10 into ``figures_dir`` (Fig. 7 marks ``solutions`` and the minimum-speed cut
    when given), and a graded study's cores (:func:`fig_gradient`); returns {name: path}."""
    figures_dir = Path(figures_dir)
    f = {k: figures_dir / v for k, v in figure_files(front).items()}
    out = {"fig7": fig7_front(front, f["fig7"], solutions, min_speed_m_s),
           "fig8": fig8_all_feasible(front, f["fig8"]),
           "fig9": fig9_length(front, f["fig9"]),
           "fig10": fig10_parallel(front, f["fig10"])}
    if "gradient" in f:
        out["gradient"] = fig_gradient(front, f["gradient"])
    return out
