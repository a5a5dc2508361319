"""The modulus range a study may search: Table I's range, narrowed to what the printer can print.

What the printer can print is the calibration's E over its *allowed* cores
(:meth:`fin_designer.calibration.Calibration.allowed_cores`): whole-layer cores leaving two
whole-layer skins of at least the printer's ``min_skin_layers``. The upper bound is therefore
E at t_inner = total - 2 * minimum skin (1.02 mm for the shipped 1.2 mm laminate), not E at the
thickest calibrated core."""

from __future__ import annotations

from pathlib import Path

from fin_designer import paths
from fin_designer.design import GENE_LOWER, GENE_UPPER, gene_index
from fin_designer.errors import CalibrationError

_E = gene_index("modulus_Pa")


def printable_modulus_bounds(printable_range_Pa) -> tuple[float, float]:
    """Table I's E range [0.1, 3] GPa intersected with a calibration's printable (low, high), Pa.

    Intersected, not replaced: below 0.1 GPa lies outside the paper's genome (and the softest
    fins fold), above the printable range no fin can be made (docs/study.md, "The problem")."""
    low = max(float(printable_range_Pa[0]), float(GENE_LOWER[_E]))
    high = min(float(printable_range_Pa[1]), float(GENE_UPPER[_E]))
    if not low < high:
        raise CalibrationError(
            f"the calibration prints {printable_range_Pa[0] * 1e-9:.3g}-{printable_range_Pa[1] * 1e-9:.3g} GPa, "
            f"outside Table I's {GENE_LOWER[_E] * 1e-9:g}-{GENE_UPPER[_E] * 1e-9:g} GPa; recalibrate or use --no-calibration")
    return low, high


def calibration_modulus_bounds(calibration, printer=None) -> tuple[float, float]:
    """The study's E bounds (Pa) for a Calibration object: Table I intersected with the moduli
    of its allowed cores (``printer``: a Printer, a number of minimum skin layers, or ``None`` for
    the printer the calibration was made on)."""
    return printable_modulus_bounds(calibration.allowed_modulus_range_Pa(printer))


def calibrated_modulus_bounds(path=None, printer=None) -> tuple[float, float] | None:
    """The study's E bounds (Pa) from the calibration at ``path`` (see
    :func:`calibration_modulus_bounds`); ``None`` when no path is given and the default calibration
    (``calibration/calibration.toml``) or the calibration stage is absent. An explicitly given
    path that cannot be read raises the calibration's own one-line error."""
    if path is None:
        path = paths.default_calibration_path()
        if not Path(path).is_file():
            return None
    from fin_designer.calibration import load_calibration

    return calibration_modulus_bounds(load_calibration(path), printer)
