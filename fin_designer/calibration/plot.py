"""Fig. 6 of the paper: specimen modulus vs inner-layer thickness, with the fitted curve(s).

Rendered to bytes in memory (no pyplot state, no file) so the caller can write it atomically,
and only after everything else has succeeded. Axes in mm and GPa (a user-facing figure).
"""

from __future__ import annotations

import io

import numpy as np

from fin_designer.calibration.curves import build_curve, damping_ratio
from fin_designer.errors import InputError
from fin_designer.ownership import figure_kind, figure_metadata

FORMATS = (".png", ".pdf", ".svg")
#: The output kind of the figure (:mod:`fin_designer.ownership`): recognised by its tag.
CALIBRATION_FIGURE = figure_kind("calibration-fig6", "a calibration figure")
_STYLE = {"three-layer": "-", "linear": "--", "monotone": ":"}


def render_fig6(cal, candidates: dict, suffix: str, damping_candidates: dict | None = None) -> bytes:
    """Image bytes (format from ``suffix``): means +- std of each specimen, every fitted curve.

    With a damping calibration (``cal.damping``) a second panel shows the damping ratio per
    specimen (least squares +- std, log decrement) and the candidate damping curves.
    """
    suffix = suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"--plot file must end in {', '.join(FORMATS)}, got {suffix or 'no extension'!r}")
    fig = draw_fig6(cal, candidates, damping_candidates)
    buf = io.BytesIO()
    meta = figure_metadata(CALIBRATION_FIGURE, suffix) | ({"Date": None} if suffix == ".pdf" else {})
    fig.savefig(buf, format=suffix[1:], bbox_inches="tight", metadata=meta)
    return buf.getvalue()


def draw_fig6(cal, candidates: dict, damping_candidates: dict | None = None):
    """The matplotlib Figure :func:`render_fig6` writes (no pyplot state)."""
    from matplotlib.figure import Figure

    two = cal.damping is not None
    fig = Figure(figsize=(11.5 if two else 6.0, 4.2), dpi=150)
    ax = fig.add_subplot(1, 2 if two else 1, 1)
    t = np.array([s.t_inner_m for s in cal.specimens]) * 1e3
    E = np.array([s.E_Pa for s in cal.specimens]) / 1e9
    sd = np.array([s.E_std_Pa for s in cal.specimens]) / 1e9
    ax.errorbar(t, E, yerr=sd, fmt="o", color="k", capsize=3, label="specimen mean +- std")
    grid = np.linspace(cal.t_inner_min_m, cal.t_inner_max_m, 200)
    for kind, fit in candidates.items():
        if fit.error:
            continue
        curve = build_curve(kind, fit.params, cal.total_thickness_m)
        chosen = kind == cal.kind
        ax.plot(grid * 1e3, np.asarray(curve.modulus(grid)) / 1e9, _STYLE.get(kind, "-"),
                lw=2.0 if chosen else 1.0, label=f"{kind} (RMSE {fit.quality['rmse_Pa'] / 1e6:.2f} MPa)" + (" [chosen]" if chosen else ""))
    core, skin = "core", "skin"
    if cal.printer:  # the material names come from the printer profile, never from the code
        from fin_designer.materials import load_printer_materials

        by_role = load_printer_materials(cal.printer)
        core, skin = by_role["core"].name, by_role["skin"].name
    ax.set_xlabel(f"inner ({core}) layer thickness t_inner [mm]")
    ax.set_ylabel("effective modulus E [GPa]")
    ax.set_title(f"Printer calibration, {cal.printer or 'printer not recorded'} "
                 f"({cal.total_thickness_m * 1e3:.3g} mm {skin}/{core}/{skin} fin)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if two:
        _damping_panel(fig.add_subplot(1, 2, 2), cal.damping, damping_candidates or {}, core)
        fig.tight_layout()
    return fig


_DAMPING_STYLE = {"strain-energy": "-", "linear": "--"}


def _damping_panel(ax, damping, candidates: dict, core: str) -> None:
    t = np.array([s.t_inner_m for s in damping.specimens]) * 1e3
    z = np.array([s.zeta for s in damping.specimens])
    sd = np.array([s.zeta_std for s in damping.specimens])
    ld = np.array([s.zeta_logdec for s in damping.specimens])
    ax.errorbar(t, z, yerr=sd, fmt="o", color="k", capsize=3, label="specimen mean +- std (least squares)")
    ax.plot(t, ld, "x", color="0.45", label="log decrement (cross-check)")
    grid = np.linspace(damping.t_inner_min_m, damping.t_inner_max_m, 200)
    fits = candidates or {damping.kind: None}
    for kind, fit in fits.items():
        if fit is not None and fit.error:
            continue
        params = damping.params if fit is None else fit.params
        chosen = kind == damping.kind
        rmse = "" if fit is None else f" (RMSE {fit.quality['rmse']:.1e})"
        ax.plot(grid * 1e3, np.asarray(damping_ratio(kind, params, damping.total_thickness_m, grid)),
                _DAMPING_STYLE.get(kind, "-"), lw=2.0 if chosen else 1.0,
                label=f"{kind}{rmse}" + (" [chosen]" if chosen else ""))
    ax.set_xlabel(f"inner ({core}) layer thickness t_inner [mm]")
    ax.set_ylabel("damping ratio zeta (ring-down, in air)")
    ax.set_title("Structural damping of the printed fin")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
