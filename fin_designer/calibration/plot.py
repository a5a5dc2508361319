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
_STYLE = {"linear": "--", "monotone": ":"}  # the physical laws (three-layer, strain-energy) solid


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
    core, skin = "core", "skin"
    if cal.printer:  # the material names come from the printer profile, never from the code
        from fin_designer.materials import load_printer_materials

        by_role = load_printer_materials(cal.printer)
        core, skin = by_role["core"].name, by_role["skin"].name
    grid = np.linspace(cal.t_inner_min_m, cal.t_inner_max_m, 200)
    curves = {kind: (np.asarray(build_curve(kind, fit.params, cal.total_thickness_m).modulus(grid)) / 1e9,
                     f" (RMSE {fit.quality['rmse_Pa'] / 1e6:.2f} MPa)") for kind, fit in candidates.items() if not fit.error}
    _panel(fig.add_subplot(1, 2 if two else 1, 1), cal.specimens, ("E_Pa", "E_std_Pa", 1e9), "specimen mean +- std",
           None, grid, curves, cal.kind, core, "effective modulus E [GPa]",
           f"Printer calibration, {cal.printer or 'printer not recorded'} "
           f"({cal.total_thickness_m * 1e3:.3g} mm {skin}/{core}/{skin} fin)")
    if two:
        d = cal.damping
        grid = np.linspace(d.t_inner_min_m, d.t_inner_max_m, 200)
        fits = damping_candidates or {d.kind: None}
        curves = {kind: (np.asarray(damping_ratio(kind, d.params if fit is None else fit.params, d.total_thickness_m, grid)),
                         "" if fit is None else f" (RMSE {fit.quality['rmse']:.1e})")
                  for kind, fit in fits.items() if fit is None or not fit.error}
        _panel(fig.add_subplot(1, 2, 2), d.specimens, ("zeta", "zeta_std", 1.0), "specimen mean +- std (least squares)",
               ("zeta_logdec", "log decrement (cross-check)"), grid, curves, d.kind, core,
               "damping ratio zeta (ring-down, in air)", "Structural damping of the printed fin")
        fig.tight_layout()
    return fig


def _panel(ax, specimens, value, mean_label, extra, grid, curves, chosen, core, ylabel, title) -> None:
    """One panel: the specimens' means (``value``: attribute, its sd's attribute, divisor to the axis unit) with error
    bars, optionally a second estimate per specimen (``extra``: attribute, label), and each
    candidate curve (kind -> (values on ``grid``, label suffix)), the ``chosen`` one bold."""
    key, sd_key, scale = value
    t = np.array([s.t_inner_m for s in specimens]) * 1e3
    ax.errorbar(t, np.array([getattr(s, key) for s in specimens]) / scale,
                yerr=np.array([getattr(s, sd_key) for s in specimens]) / scale, fmt="o", color="k", capsize=3,
                label=mean_label)
    if extra is not None:
        ax.plot(t, np.array([getattr(s, extra[0]) for s in specimens]), "x", color="0.45", label=extra[1])
    for kind, (values, suffix) in curves.items():
        ax.plot(grid * 1e3, values, _STYLE.get(kind, "-"), lw=2.0 if kind == chosen else 1.0,
                label=f"{kind}{suffix}" + (" [chosen]" if kind == chosen else ""))
    ax.set_xlabel(f"inner ({core}) layer thickness t_inner [mm]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
