"""A PNG preview: the planform from above and the layup through the thickness (matplotlib, Agg).

Drawn from the validated solid (its outline and layer heights) in the materials' display
colours, so what is seen is what the files hold.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import CORE_MATERIAL, MM_PER_M, SKIN_MATERIAL, FinSolid
from fin_designer.geometry.composite import Layup


def render_png(solid: FinSolid, layup: Layup, colors: dict[str, str], title: str) -> bytes:
    """PNG bytes: top view (x-y, mm) and a cross-section through the thickness (x-z, not to scale)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    outline = solid.outline
    fig = Figure(figsize=(8, 5), dpi=120)
    top, side = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 1]})
    edge = "#777777"
    fin = outline.fin_polygon_m * MM_PER_M
    top.add_patch(Polygon(fin, closed=True, facecolor=colors[SKIN_MATERIAL], edgecolor=edge, label="skin (top view)"))
    if outline.mount is not None:
        tab = outline.tab_polygon_m * MM_PER_M
        top.add_patch(Polygon(tab, closed=True, facecolor=colors[CORE_MATERIAL], edgecolor=edge, label="mount tab"))
        for hole in outline.hole_polygons_m:
            top.add_patch(Polygon(hole * MM_PER_M, closed=True, facecolor="white", edgecolor=edge))
    b = solid.bounds_mm()
    top.set_xlim(b[0][0] - 2, b[1][0] + 2)
    top.set_ylim(b[0][1] - 2, b[1][1] + 2)
    top.set_aspect("equal")
    top.set_xlabel("x, mm")
    top.set_ylabel("y, mm")
    top.set_title(title)
    top.legend(loc="upper right", fontsize=7)
    x0, x1 = float(fin[:, 0].min()), float(fin[:, 0].max())
    z = np.array(layup.z_levels_m()) * MM_PER_M
    for (lo, hi), material in zip(zip(z[:-1], z[1:]), (SKIN_MATERIAL, CORE_MATERIAL, SKIN_MATERIAL)):
        side.add_patch(Rectangle((x0, lo), x1 - x0, hi - lo, facecolor=colors[material], edgecolor=edge))
    if outline.mount is not None:
        side.add_patch(Rectangle((0, z[0]), x0, z[-1] - z[0], facecolor=colors[CORE_MATERIAL], edgecolor=edge))
    side.set_xlim(b[0][0] - 2, b[1][0] + 2)
    side.set_ylim(-0.1, z[-1] + 0.1)
    side.set_xlabel("x, mm")
    side.set_ylabel("z, mm")
    side.set_title(f"section (z exaggerated): skin {layup.skin_m * 1e3:.3f} / core {layup.t_inner_m * 1e3:.3f} "
                   f"({layup.core_layers} layers) / skin {layup.skin_m * 1e3:.3f} mm", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def write_png(path: str | Path, solid: FinSolid, layup: Layup, colors: dict[str, str], title: str) -> Path:
    return atomic_write_bytes(path, render_png(solid, layup, colors, title))
