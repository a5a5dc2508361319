"""What an export produced (:class:`ExportReport`) and the build-sheet dictionary it records."""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import platform
from dataclasses import dataclass, field
from pathlib import Path

from fin_designer import __version__, paths
from fin_designer.geometry.bodies import MM_PER_M, FinSolid
from fin_designer.geometry.composite import Layup
from fin_designer.geometry.outline import FinOutline
from fin_designer.optimize.solutions import NamedSolution

SHEET_SCHEMA = "fin-designer/build-sheet@1"


@dataclass(frozen=True)
class ExportReport:
    """One solution's export: where the files are and the numbers they were built from (SI).

    files : kind ('3mf', 'stl:<material>', 'step', 'build_json', 'build_md', 'png') -> final path.
    """

    name: str
    directory: Path
    files: dict[str, Path]
    layup: Layup
    volumes_mm3: dict[str, float]
    mass_kg: dict[str, float]
    warnings: tuple[str, ...] = ()
    checks: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "directory": str(self.directory),
            "files": {k: str(v) for k, v in self.files.items()},
            "layup": self.layup.as_dict(),
            "volumes_mm3": dict(self.volumes_mm3),
            "mass_kg": dict(self.mass_kg),
            "warnings": list(self.warnings),
            "checks": self.checks,
        }


def software_versions(step: bool) -> dict[str, str]:
    names = ["numpy", "manifold3d", "lib3mf", "pillow"] + (["cadquery"] if step else [])
    out = {"fin-designer": __version__, "python": platform.python_version()}
    for n in names:
        try:
            out[n] = importlib.metadata.version(n)
        except importlib.metadata.PackageNotFoundError:
            out[n] = "unknown"
    return out


def build_sheet(*, solution: NamedSolution, solution_source: str, not_given: tuple[str, ...], predicted: dict,
                layup: Layup, outline: FinOutline, solid: FinSolid, materials: dict, roles: dict, printer,
                calibration: dict, robot_name: str, files: dict[str, str], checks: dict, warnings: tuple[str, ...],
                step: bool) -> dict:
    """The build-sheet dictionary (JSON-able). ``materials``: name -> Material; ``roles``: "skin"/"core"
    -> material name; ``files``: name -> sha256. Paths are project-relative or bare file names."""
    d = solution.design
    volumes = solid.volume_by_material_mm3()
    mount = outline.mount
    return {
        "schema": SHEET_SCHEMA,
        "name": solution.name,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        "solution_source": paths.portable_name(solution_source) if Path(solution_source).is_absolute()
        else solution_source,
        "robot": robot_name,
        "genes": {"si": d.as_dict(), "display": d.display(), "not_given": list(not_given)},
        "predicted": predicted,
        "robustness": dict(getattr(solution, "robustness", {}) or {}),
        "layup": layup.as_dict(),
        "geometry": {
            "length_mm": round(outline.planform.length_m * MM_PER_M, 9),
            "height_mm": round(outline.planform.height_m * MM_PER_M, 9),
            "corner_radius_mm": outline.planform.corner_radius_m * MM_PER_M,
            **({} if outline.planform.segment_heights_m is None else  # a planform's, root to tip
               {"segment_heights_mm": [h * MM_PER_M for h in outline.planform.segment_heights_m]}),
            "hydrodynamic_area_mm2": outline.planform.ideal_area_m2() * MM_PER_M**2,
            "fin_root_x_mm": outline.fin_root_x_m * MM_PER_M,
            "mount": None if mount is None else {
                "profile": paths.portable_name(mount.source) if mount.source else "", "tab_length_mm": mount.tab_length_m * MM_PER_M,
                "tab_width_mm": mount.tab_width_m * MM_PER_M, "hole_count": mount.hole_count,
                "hole_diameter_mm": mount.hole_diameter_m * MM_PER_M, "hole_pitch_mm": mount.hole_pitch_m * MM_PER_M,
                "description": (f"{mount.tab_length_m * MM_PER_M:.1f} x {mount.tab_width_m * MM_PER_M:.1f} mm "
                                f"{roles['core']} tab, full thickness, {mount.hole_count} x "
                                f"{mount.hole_diameter_m * MM_PER_M:.2f} mm holes at "
                                f"{mount.hole_pitch_m * MM_PER_M:.1f} mm pitch, before the fin root")},
            "bounds_mm": solid.bounds_mm().tolist(),
            "bodies": [{"name": b.name, "material": b.material, "volume_mm3": b.volume_mm3} for b in solid.bodies],
        },
        "materials": {m: {"role": materials[m].role, "trade_name": materials[m].trade_name,
                          "volume_mm3": volumes[m], "density_kg_m3": materials[m].density_kg_m3,
                          "display_color": materials[m].display_color,
                          "mass_g": volumes[m] * 1e-9 * materials[m].density_kg_m3 * 1e3} for m in volumes},
        "printer": {"name": printer.name, "description": printer.description, "mode": printer.print_mode,
                    "layer_pitch_m": printer.layer_pitch_m, "tray_size_m": list(printer.tray_size_m),
                    "min_feature_m": printer.min_feature_m, "min_skin_layers": printer.min_skin_layers,
                    "dimension_step_m": printer.dimension_step_m,
                    "skin_material": roles["skin"], "core_material": roles["core"]},
        "calibration": calibration,
        "files": files,
        "validation": checks,
        "warnings": list(warnings),
        "software": software_versions(step),
    }
