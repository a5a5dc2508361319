"""The paper's study figures (Figs. 7-10) with matplotlib (Agg), written atomically as PNG."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from fin_designer.design import GENE_NAMES
from fin_designer.fileio import atomic_write_bytes

_GENE_LABELS = ("A (rad)", "F (Hz)", "L (cm)", "d (cm)", "E (GPa)", "zeta")


def _figure(ncols: int = 1):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(5.0 * ncols, 4.0), squeeze=False)
    return plt, fig, axes[0]


def _save(plt, fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def _objective_axes(ax):
    ax.set_xlabel("speed (cm/s)")
    ax.set_ylabel("efficiency")
    ax.grid(alpha=0.3)


def fig7_front(front, path: Path) -> Path:
    """Fig. 7: the combined Pareto front, speed vs efficiency."""
    plt, fig, (ax,) = _figure()
    c = front.columns
    ax.plot(c["speed_m_s"] * 100, c["efficiency"], "o-", ms=4, lw=0.8)
    ax.set_title(f"Combined Pareto front ({len(front)} designs)")
    _objective_axes(ax)
    return _save(plt, fig, path)


def fig8_all_feasible(front, path: Path) -> Path:
    """Fig. 8: every feasible design evaluated, the combined front highlighted."""
    plt, fig, (ax,) = _figure()
    a = front.feasible_all
    ax.scatter(a["speed_m_s"] * 100, a["efficiency"], s=2, c="0.7", rasterized=True, label="all feasible")
    ax.scatter(front.columns["speed_m_s"] * 100, front.columns["efficiency"], s=10, c="C3", label="front")
    ax.legend(loc="best")
    ax.set_title("All feasible solutions")
    _objective_axes(ax)
    return _save(plt, fig, path)


def fig9_length(front, path: Path) -> Path:
    """Fig. 9: fin length against each objective, over the front."""
    plt, fig, axes = _figure(2)
    c = front.columns
    for ax, key, label, scale in ((axes[0], "speed_m_s", "speed (cm/s)", 100), (axes[1], "efficiency", "efficiency", 1)):
        ax.scatter(c["length_m"] * 100, c[key] * scale, s=10)
        ax.set_xlabel("fin length L (cm)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    return _save(plt, fig, path)


def fig10_parallel(front, path: Path) -> Path:
    """Fig. 10: parallel coordinates of the front's genes scaled to [0, 1] within their bounds,
    coloured by speed."""
    plt, fig, (ax,) = _figure()
    p = front.settings.problem
    lo, hi = np.array(p.lower), np.array(p.upper)
    u = (front.genes - lo) / (hi - lo)
    speed = front.columns["speed_m_s"]
    span = np.ptp(speed) if len(speed) else 0.0
    shade = (speed - speed.min()) / span if span > 0 else np.zeros_like(speed)
    cmap = plt.get_cmap("viridis")
    x = np.arange(len(GENE_NAMES))
    for row, s in zip(u, shade):
        ax.plot(x, row, color=cmap(s), lw=0.8, alpha=0.8)
    ax.set_xticks(x, _GENE_LABELS)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("scaled gene (0 = lower bound, 1 = upper)")
    ax.set_title("Front genes (colour: speed, yellow = fastest)")
    return _save(plt, fig, path)


def write_figures(front, figures_dir: Path) -> dict[str, Path]:
    """Write Figs. 7-10 into ``figures_dir``; returns {name: path}."""
    figures_dir = Path(figures_dir)
    return {"fig7": fig7_front(front, figures_dir / "fig7_front.png"),
            "fig8": fig8_all_feasible(front, figures_dir / "fig8_all_feasible.png"),
            "fig9": fig9_length(front, figures_dir / "fig9_length.png"),
            "fig10": fig10_parallel(front, figures_dir / "fig10_parallel.png")}
