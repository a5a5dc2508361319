"""The print-file formats of an export, in one table (as trimesh's ``exchange/`` keeps its exporters).

Each format is one module with a writer and an independent re-reader that checks the file against
the :class:`~fin_designer.export.ExportPlan` it was written from; :data:`FORMATS` names each one,
its file and its writer. :func:`fin_designer.export.export_solutions` writes every entry, in this
order, into the export directory, whose marker (:data:`fin_designer.export.EXPORT`) owns the files. Adding a
format is its module and one entry here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from fin_designer.export import step, stl, threemf


@dataclass(frozen=True)
class Format:
    """One print-file format: ``name`` keys its file in ``ExportReport.files`` and its check in the
    build sheet (``name:<material>`` when ``per_material``: one file ``<fin>-<material><extension>``
    per material, as Objet Studio takes STL; else one ``<fin><extension>``). ``write(path, plan,
    material) -> path`` (material None unless per material); ``check(path, plan, material) ->
    dict`` re-reads the file, compares it with
    the plan (GeometryError on a mismatch) and says what it found. ``optional``: skipped by
    ``step=False`` (``export --no-step``), the slow format."""

    name: str
    extension: str
    write: Callable
    check: Callable
    per_material: bool = False
    optional: bool = False

    def files(self, fin: str, materials) -> list[tuple[str, str, str | None]]:
        """(key, file name, material) of each file this format writes for fin ``fin``."""
        if not self.per_material:
            return [(self.name, f"{fin}{self.extension}", None)]
        return [(f"{self.name}:{m}", f"{fin}-{m}{self.extension}", m) for m in materials]


FORMATS = (
    Format("3mf", ".3mf", threemf.write_export, threemf.check_export),
    Format("stl", ".stl", stl.write_export, stl.check_export, per_material=True),
    Format("step", ".step", step.write_export, step.check_export, optional=True),
)

