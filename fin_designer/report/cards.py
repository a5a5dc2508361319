"""The numbers on each design's card: layup, planform placement and the printable check.

Every number comes from the library the export uses (``fin_layup``, ``layout``),
so a card shows what ``fin-designer export`` would print for that design; only the solid-model
validation (manifold3d), which takes about a second per fin, is left to the export itself.
Lengths are returned in mm, moduli in GPa: these dictionaries are a file format (the page's JSON).
"""

from __future__ import annotations

import math

import numpy as np

from fin_designer.design import FinDesign
from fin_designer.errors import FinDesignerError
from fin_designer.export import buildsheet
from fin_designer.genome import Layout
from fin_designer.geometry.composite import fin_layup
from fin_designer.geometry.outline import Planform, layout

MM = 1e3


def _design(genes: dict[str, float]) -> FinDesign | None:
    """The design of one row: graded when the row has graded genes (NaN: a row without them)."""
    try:
        return FinDesign.from_dict(Layout.given(genes))
    except (FinDesignerError, TypeError, ValueError):
        return None


def mount_dict(mount, core_material: str) -> dict | None:
    """The build sheet's mount tab (:func:`fin_designer.export.buildsheet.mount_dict`) and, for the
    card's drawing, its holes' x from the tab's free end (mm)."""
    if mount is None:
        return None
    return {**buildsheet.mount_dict(mount, core_material),
            "hole_x_mm": (mount.hole_centres_m(0.0, mount.tab_width_m / 2)[:, 0] * MM).tolist()}


def card_columns(genes: dict[str, np.ndarray], robot, calibration, printer, mount) -> dict[str, list]:
    """Per-design card numbers for the designs whose SI genes are ``genes`` (arrays of length n).

    Returns columns (lists of length n): ``t_inner_mm``, ``core_layers``, ``skin_mm`` and
    ``skin_layers`` (the thinner skin), ``skin_bottom_mm`` and ``skin_top_mm`` (one layer apart for
    an odd core), ``E_achieved_GPa``, ``fin_y0_mm``, ``tab_y0_mm``, ``printable`` ('yes',
    'warn', 'no') and ``checks`` (a list of one-line findings per design), and with a planform
    among the designs ``fin_outline_mm`` (its placed outline, [x list, y list] mm, drawn to scale;
    None for a rectangle). Without a calibration the layup columns are None and the check says so.
    """
    n = len(genes["length_m"])
    out = {k: [None] * n for k in ("t_inner_mm", "core_layers", "skin_mm", "skin_layers", "skin_bottom_mm",
                                   "skin_top_mm", "E_achieved_GPa", "fin_y0_mm", "tab_y0_mm", "printable", "checks")}
    tray = np.asarray(printer.tray_size_m) if printer is not None else None
    for i in range(n):
        d = _design({k: float(v[i]) for k, v in genes.items()})
        checks, verdict = [], "yes"
        out["printable"][i], out["checks"][i] = "no", ["genes outside the genome's bounds"]  # until it is known
        if d is None:
            continue
        try:
            outline = layout(Planform.of_heights(d.length_m, d.segment_heights_m or (d.height_m,)), mount)
        except FinDesignerError as exc:  # a planform whose span runs out at an end
            out["checks"][i] = [str(exc).split(";")[0]]
            continue
        if d.segment_heights_m is not None:  # a planform: the card draws its outline, mm
            out.setdefault("fin_outline_mm", [None] * n)[i] = (outline.fin_polygon_m * MM).T.tolist()
        out["fin_y0_mm"][i] = float(outline.fin_polygon_m[:, 1].min() * MM)
        out["tab_y0_mm"][i] = None if outline.tab_polygon_m is None else float(outline.tab_polygon_m[:, 1].min() * MM)
        if calibration is None:
            checks.append("no calibration: core thickness unknown (run `fin-designer calibrate`)")
            verdict = "warn"
        else:
            try:
                lay = fin_layup(d, robot, calibration, printer)
            except FinDesignerError as exc:
                out["checks"][i] = [str(exc).split(";")[0]]
                continue
            out["t_inner_mm"][i] = lay.t_inner_m * MM
            out["core_layers"][i] = lay.core_layers
            out["skin_mm"][i] = lay.skin_m * MM
            out["skin_layers"][i] = round(lay.skin_layers, 3)
            out["skin_bottom_mm"][i] = lay.skin_bottom_m * MM
            out["skin_top_mm"][i] = lay.skin_top_m * MM
            out["E_achieved_GPa"][i] = lay.modulus_achieved_Pa * 1e-9
            for k, v in lay.card_fields().items():  # a stepped core, root first (the card draws its side section)
                out.setdefault(k, [None] * n)[i] = v
            checks += lay.card_checks()
            checks.append(f"E {d.modulus_Pa * 1e-9:.3f} GPa is printable: core {lay.core_layers} layers = "
                          f"{lay.t_inner_m * MM:.3f} mm gives {lay.modulus_achieved_Pa * 1e-9:.3f} GPa "
                          f"({lay.relative_error * 100:+.2f} %)")
            if getattr(calibration, "has_damping", False):
                try:
                    zeta = float(calibration.damping_ratio_at(lay.t_inner_m))
                    checks.append(f"damping of that core (ring-down calibration): zeta = {zeta:.4f}")
                except FinDesignerError as exc:
                    checks.append(str(exc).split(";")[0])
            for w in lay.warnings:
                checks.append(w)
                verdict = "warn"
        if tray is not None:
            xy = np.concatenate([p for p in (outline.fin_polygon_m, outline.tab_polygon_m) if p is not None])
            size = np.array([*np.ptp(xy, axis=0), robot.fin_thickness_m])
            if np.any(size > tray):
                checks.append(f"{(size * MM).round(1).tolist()} mm does not fit the {printer.name} tray "
                              f"{(tray * MM).round(0).tolist()} mm")
                verdict = "no"
            else:
                checks.append(f"fits the {printer.name} tray ({size[0] * MM:.1f} x {size[1] * MM:.1f} x "
                              f"{size[2] * MM:.2f} mm with the tab)")
        out["printable"][i], out["checks"][i] = verdict, checks
    return out


def finite_or_none(values) -> list:
    """A float array as a JSON-able list, NaN and inf as None."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, float)]
