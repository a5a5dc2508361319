"""The build sheet: everything needed to print, check and trace one fin (JSON + Markdown).

The JSON is the record (SI keys with the unit in every name, plus mm/GPa/g copies where a person
reads them); the Markdown renders the same dictionary for the print-room. Both are written from
one dictionary (:func:`build_sheet`) so they cannot disagree.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import platform
from functools import singledispatch
from pathlib import Path

from fin_designer import __version__, paths
from fin_designer.fileio import atomic_write_text
from fin_designer.geometry.bodies import MM_PER_M
from fin_designer.geometry.composite import GradedLayup, layup_kind

SHEET_SCHEMA = "fin-designer/build-sheet@1"


def version_of(dist: str, missing: str = "unknown") -> str:
    """The installed version of distribution ``dist`` (``missing`` when it is not installed)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return missing


def software_versions(step: bool) -> dict[str, str]:
    names = ["numpy", "manifold3d", "lib3mf", "pillow"] + (["cadquery"] if step else [])
    return {"fin-designer": __version__, "python": platform.python_version(), **{n: version_of(n) for n in names}}


def mount_dict(mount, core_material: str) -> dict | None:
    """The mount tab (a :class:`~fin_designer.geometry.MountProfile`, or None) as the build sheet
    and the report card describe it, mm: its profile file, tab, holes and a line of text."""
    if mount is None:
        return None
    length, width, hole, pitch = (v * MM_PER_M for v in (mount.tab_length_m, mount.tab_width_m,
                                                          mount.hole_diameter_m, mount.hole_pitch_m))
    return {"profile": paths.portable_name(mount.source) if mount.source else "", "tab_length_mm": length,
            "tab_width_mm": width, "hole_count": mount.hole_count, "hole_diameter_mm": hole, "hole_pitch_mm": pitch,
            "description": f"{length:.1f} x {width:.1f} mm {core_material} tab, full thickness, {mount.hole_count} x "
                           f"{hole:.2f} mm holes at {pitch:.1f} mm pitch, before the fin root"}


def build_sheet(plan, *, solution_source: str, files: dict[str, str], checks: dict, step: bool) -> dict:
    """The build-sheet dictionary (JSON-able) of ``plan`` (an :class:`~fin_designer.export.ExportPlan`);
    ``files``: name -> sha256. Paths are project-relative or bare file names."""
    solution, outline, solid, materials, roles, printer = (plan.solution, plan.outline, plan.solid, plan.materials,
                                                           plan.roles, plan.printer)
    d = solution.design
    volumes, masses = plan.volumes_mm3, plan.mass_kg
    return {
        "schema": SHEET_SCHEMA,
        "name": solution.name,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        "solution_source": paths.portable_name(solution_source) if Path(solution_source).is_absolute()
        else solution_source,
        "robot": plan.robot.name,
        "genes": {"si": d.as_dict(), "display": d.display(), "not_given": list(plan.not_given)},
        "predicted": plan.predicted,
        "robustness": dict(solution.robustness),
        "layup": plan.layup.as_dict(),
        "geometry": {
            "length_mm": round(outline.planform.length_m * MM_PER_M, 9),
            "height_mm": round(outline.planform.height_m * MM_PER_M, 9),
            "corner_radius_mm": outline.planform.corner_radius_m * MM_PER_M,
            **({} if outline.planform.segment_heights_m is None else  # a planform's, root to tip
               {"segment_heights_mm": [h * MM_PER_M for h in outline.planform.segment_heights_m]}),
            "hydrodynamic_area_mm2": outline.planform.ideal_area_m2() * MM_PER_M**2,
            "fin_root_x_mm": outline.fin_root_x_m * MM_PER_M,
            "mount": mount_dict(outline.mount, roles["core"]),
            "bounds_mm": solid.bounds_mm().tolist(),
            "bodies": [{"name": b.name, "material": b.material, "volume_mm3": b.volume_mm3} for b in solid.bodies],
        },
        "materials": {m: {"role": materials[m].role, "trade_name": materials[m].trade_name,
                          "volume_mm3": volumes[m], "density_kg_m3": materials[m].density_kg_m3,
                          "display_color": materials[m].display_color, "mass_g": masses[m] * 1e3} for m in volumes},
        "printer": {"name": printer.name, "description": printer.description, "mode": printer.print_mode,
                    "layer_pitch_m": printer.layer_pitch_m, "tray_size_m": list(printer.tray_size_m),
                    "min_feature_m": printer.min_feature_m, "min_skin_layers": printer.min_skin_layers,
                    "dimension_step_m": printer.dimension_step_m,
                    "skin_material": roles["skin"], "core_material": roles["core"]},
        "calibration": plan.calibration_info,
        "files": files,
        "validation": checks,
        "warnings": list(plan.layup.warnings),
        "software": software_versions(step),
    }


def write_json(path: str | Path, sheet: dict) -> Path:
    return atomic_write_text(path, json.dumps(sheet, indent=2, sort_keys=False, allow_nan=False) + "\n")


def _row(*cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _skin_rows(lay: dict, material: str) -> list[str]:
    """One row for equal skins; a bottom and a top row when they differ (an odd core)."""
    bottom, top = lay["skin_bottom_m"], lay["skin_top_m"]
    pitch = lay["layer_pitch_m"]
    if abs(bottom - top) <= 1e-6 * pitch:
        return [_row(f"each skin ({material})", f"{lay['skin_m'] * 1e3:.3f} mm = {lay['skin_layers']:.1f} layers")]
    return [_row(f"bottom skin, tray side ({material})", f"{bottom * 1e3:.3f} mm = {bottom / pitch:.1f} layers"),
            _row(f"top skin ({material})", f"{top * 1e3:.3f} mm = {top / pitch:.1f} layers "
                                             f"(odd core: skins one layer apart)")]


def to_markdown(sheet: dict) -> str:
    """A human-readable rendering of the build-sheet dictionary."""
    g, lay, pred, prn = sheet["genes"], sheet["layup"], sheet["predicted"], sheet["printer"]
    kind = layup_kind(lay)  # what the sheet says of a laminate dispatches on its kind
    out = [f"# Build sheet: {sheet['name']}", "",
           f"Solution from `{sheet['solution_source'] or 'explicit genes'}`, exported {sheet['created_utc']} "
           f"by fin-designer {sheet['software']['fin-designer']}.", ""]
    if sheet["warnings"]:
        out += ["## Warnings", ""] + [f"- {w}" for w in sheet["warnings"]] + [""]
    out += ["## Design (genes)", "", _row("gene", "value", "unit"), _row("---", "---:", "---")]
    for key, value in g["display"].items():
        name, _, unit = key.rpartition("_")
        if key.startswith("damping_ratio"):  # dimensionless: the suffix is part of the name, not a unit
            name, unit = key, "-"
        out.append(_row(name, f"{value:.6g}", unit))
    if g.get("not_given"):
        out += ["", f"Not given (box midpoints used, no prediction): {', '.join(g['not_given'])}."]
    out += ["", "## Predicted swimming (the printed part)", ""]
    if pred.get("speed_m_s") is not None:
        def cells(p):
            return (f"{p['speed_m_s'] * 100:.3f} cm/s", _fmt(p.get("efficiency"), ".3f"),
                    f"{_fmt(p.get('power_W') and p['power_W'] * 1e3, '.3f')} mW")

        asked = pred.get("as_designed")
        if not (asked and asked.get("speed_m_s") is not None and pred.get("power_W") and asked.get("power_W")):
            asked = None  # no design as asked to set beside the printed part
        printed, designed = _part_texts.dispatch(kind)(lay, asked)
        out += [_row("part", "speed", "efficiency", "power"), _row("---", "---:", "---:", "---:"),
                _row(f"printed ({printed})", *cells(pred))]
        if asked:
            out.append(_row(f"as designed ({designed}; not printable)", *cells(asked)))
            out += ["", f"The printed part swims {(pred['speed_m_s'] / asked['speed_m_s'] - 1) * 100:+.1f} % in speed "
                        f"and draws {(pred['power_W'] / asked['power_W'] - 1) * 100:+.1f} % power against the "
                        "design as asked."]
        out += ["", f"Source: {pred.get('source', '')}."]
    rob = sheet.get("robustness") or {}
    if rob.get("samples"):
        def pct(key):
            return "-" if rob.get(key) is None else f"{rob[key] * 100:.0f}"

        out += ["", f"Robustness over {rob['samples']} tolerance samples (printer, calibration, servo and water "
                    "tolerances; the solutions file's `[solutions.robustness]`):", "",
                _row("invalid", "over the power limit", "speed median", "speed 10th percentile",
                     "efficiency 10th percentile"), _row("---:", "---:", "---:", "---:", "---:"),
                _row(f"{pct('invalid_fraction')} %", f"{pct('over_power_fraction')} %",
                     f"{_fmt(rob.get('speed_m_s_median') and rob['speed_m_s_median'] * 100, '.3f')} cm/s",
                     f"{_fmt(rob.get('speed_m_s_p10') and rob['speed_m_s_p10'] * 100, '.3f')} cm/s",
                     _fmt(rob.get("efficiency_p10"), ".3f"))]
    else:
        out.append(f"No prediction: {pred.get('source', '')}.")
    out += _layup_rows.dispatch(kind)(lay, prn)
    out += _geometry_rows(sheet)
    return "\n".join(out)


# What the sheet says about each laminate kind, registered by kind.
@singledispatch
def _part_texts(lay: dict, asked: dict | None) -> tuple[str, str | None]:
    """The printed part, and the design as asked (the prediction's ``as_designed``) beside it."""
    return (f"E {lay['modulus_achieved_Pa'] / 1e9:.4f} GPa, {lay['core_layers']}-layer core",
            None if not asked else f"E {asked['modulus_Pa'] / 1e9:.4f} GPa, damping {asked['damping_ratio']:.4g}")


@_part_texts.register(GradedLayup)
def _(lay: dict, asked: dict | None) -> tuple[str, str | None]:
    return (f"graded: cores {'/'.join(str(n) for n in lay['segment_core_layers'])} layers",
            None if not asked else f"graded E {'/'.join(f'{e / 1e9:.4g}' for e in asked['segment_moduli_Pa'])} GPa, "
            f"damping {'/'.join(f'{z:.4g}' for z in asked['segment_damping_ratios'])}")


@singledispatch
def _layup_rows(lay: dict, prn: dict) -> list[str]:
    """The layup section of the sheet: one laminate (a stepped core registers its own)."""
    out = ["", "## Composite layup (bottom to top: skin / core / skin)", "",
           _row("quantity", "value"), _row("---", "---:"),
           _row("target modulus", f"{lay['modulus_target_Pa'] / 1e9:.4f} GPa"),
           _row("achieved modulus", f"{lay['modulus_achieved_Pa'] / 1e9:.4f} GPa "
                                    f"({lay['relative_error'] * 100:+.2f} %)"),
           _row(f"core ({prn['core_material']}) t_inner", f"{lay['t_inner_m'] * 1e3:.3f} mm = {lay['core_layers']} "
                                                         f"layers of {lay['layer_pitch_m'] * 1e6:.3g} um"),
           *_skin_rows(lay, prn['skin_material']),
           _row("total thickness", f"{lay['total_thickness_m'] * 1e3:.3f} mm = {lay['total_layers']} layers"),
           _row("damping ratio of the print", "not calibrated" if lay.get("damping_ratio") is None
                else f"{lay['damping_ratio']:.4f} ({lay['damping_source']})"),
           _row("segments N x length l", f"{lay['n_segments']} x {lay['segment_length_m'] * 1e3:.2f} mm"),
           "", "Joint stiffness K_s = E d h^3 / (12 l) (paper Eq. 6), N mm/rad:", "",
           _row("segment", "K_s at target E", "K_s at achieved E"), _row("---:", "---:", "---:")]
    for i, (kt, ka) in enumerate(zip(lay["stiffness_target_N_m_rad"], lay["stiffness_achieved_N_m_rad"]), 1):
        out.append(_row(i, f"{kt * 1e3:.4f}", f"{ka * 1e3:.4f}"))
    return out


@_layup_rows.register(GradedLayup)
def _graded_rows(lay: dict, prn: dict) -> list[str]:
    """A graded fin's stepped layup: one row per segment (docs/fabrication.md "Graded fins")."""
    pitch = lay["layer_pitch_m"]
    out = ["", "## Graded layup (a stepped core: bottom to top skin / core / skin in every segment)", "",
           f"The core ({prn['core_material']}) steps at the segment joints, x = i l from the fin root "
           f"(l = L / N = {lay['segment_length_m'] * 1e3:.2f} mm, N = {lay['n_segments']}); every step is whole "
           f"{pitch * 1e6:.3g} um layers, centred in the {lay['total_thickness_m'] * 1e3:.3f} mm = "
           f"{lay['total_layers']}-layer laminate (an odd core's extra skin layer at the bottom). "
           f"Skins ({prn['skin_material']}) of at least {prn['min_skin_layers']} layers everywhere. "
           "K_i = E_i d h^3 / (12 l) (paper Eq. 6).", "",
           _row("segment", "x from root mm", "core layers", "t_inner mm", "bottom skin", "top skin", "target E GPa",
                "achieved E GPa", "zeta", "K_i target N mm/rad", "K_i achieved N mm/rad"),
           _row("---:", "---", "---:", "---:", "---:", "---:", "---:", "---:", "---:", "---:", "---:")]
    for seg in lay["segments"]:
        x0, x1 = seg["x_from_root_m"]
        out.append(_row(seg["segment"], f"{x0 * 1e3:.2f}-{x1 * 1e3:.2f}", seg["core_layers"],
                        f"{seg['t_inner_m'] * 1e3:.3f}", f"{seg['skin_bottom_m'] * 1e3:.3f} mm = "
                        f"{seg['skin_bottom_layers']:.0f} layers", f"{seg['skin_top_m'] * 1e3:.3f} mm = "
                        f"{seg['skin_top_layers']:.0f} layers", f"{seg['modulus_target_Pa'] / 1e9:.4f}",
                        f"{seg['modulus_achieved_Pa'] / 1e9:.4f} ({seg['relative_error'] * 100:+.2f} %)",
                        _fmt(seg["damping_ratio"], ".4f"), f"{seg['stiffness_target_N_m_rad'] * 1e3:.4f}",
                        f"{seg['stiffness_achieved_N_m_rad'] * 1e3:.4f}"))
    out += ["", "zeta: the ring-down calibration's damping of each step's core"
            + ("" if lay.get("damping_ratio") is not None else " (not calibrated: -)") + "."]
    return out


def _geometry_rows(sheet: dict) -> list[str]:
    geo, prn, cal = sheet["geometry"], sheet["printer"], sheet["calibration"]
    out = ["", "## Geometry", "",
            f"- Planform {geo['length_mm']:.2f} x {geo['height_mm']:.2f} mm (L x d), trailing-edge corner "
            f"radius {geo['corner_radius_mm']:.2f} mm; lying flat, thickness along z.",
            *([] if not geo.get("segment_heights_mm") else [
                "- Planform: segment heights " + "/".join(f"{h:.2f}" for h in geo["segment_heights_mm"])
                + " mm, root to tip, each at its segment's centre, straight edges between, symmetric about the "
                f"mid-line; {geo['height_mm']:.2f} mm is the widest span."]),
            f"- Mount: {geo['mount']['description'] if geo['mount'] else 'none (--no-mount)'}.",
            f"- Bounding box {geo['bounds_mm'][1][0]:.2f} x {geo['bounds_mm'][1][1]:.2f} x "
            f"{geo['bounds_mm'][1][2]:.3f} mm from the origin.", "",
            _row("body", "material", "volume mm^3"), _row("---", "---", "---:")]
    for body in geo["bodies"]:
        out.append(_row(body["name"], body["material"], f"{body['volume_mm3']:.3f}"))
    out += ["", _row("material", "volume mm^3", "density kg/m^3", "mass g"), _row("---", "---:", "---:", "---:")]
    for m, v in sheet["materials"].items():
        out.append(_row(m, f"{v['volume_mm3']:.3f}", f"{v['density_kg_m3']:.0f}", f"{v['mass_g']:.4f}"))
    out += ["", "## Printer", "",
            f"- {prn['name']} ({prn['description']}): {prn['mode']} mode, {prn['layer_pitch_m'] * 1e6:.3g} um layers, "
            f"skins of at least {prn['min_skin_layers']} layers, tray "
            f"{' x '.join(f'{s * 1e3:.0f}' for s in prn['tray_size_m'])} mm, minimum feature "
            f"{prn['min_feature_m'] * 1e3:.2f} mm.",
            "- Objet Studio: insert the per-material STL files together as an assembly, units mm, "
            "and give each file its material. GrabCAD Print: open the 3MF.", "",
            "## Calibration", "",
            *(["- **SYNTHETIC**: this calibration was fitted to synthetic load-cell data, not to printed "
               "specimens; calibrate your printer before trusting the core thickness."] if cal.get("synthetic") else []),
            f"- File `{cal['path']}` (sha256 `{cal['sha256']}`), made on the {cal.get('printer') or 'unrecorded printer'}, "
            f"kind {cal['kind']}, printable {cal['printable_range_Pa'][0] / 1e9:.4g}-"
            f"{cal['printable_range_Pa'][1] / 1e9:.4g} GPa.",
            f"- Fitted from `{cal['source_path']}` (sha256 `{cal['source_sha256']}`).", "",
            "## Files", "", _row("file", "sha256"), _row("---", "---")]
    for fname, digest in sheet["files"].items():
        out.append(_row(fname, f"`{digest}`"))
    out += ["", "## Software", "", ", ".join(f"{k} {v}" for k, v in sheet["software"].items()), ""]
    return out


def write_markdown(path: str | Path, sheet: dict) -> Path:
    return atomic_write_text(path, to_markdown(sheet))
