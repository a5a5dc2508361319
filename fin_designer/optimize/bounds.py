"""The modulus range a study may search: the printable range of a printer calibration."""

from __future__ import annotations

from pathlib import Path

from fin_designer import paths


def calibrated_modulus_bounds(path=None) -> tuple[float, float] | None:
    """(low, high) Pa printable by the calibration at ``path``; ``None`` when no path is given and
    the default calibration (``calibration/calibration.toml``) or the calibration stage is absent.
    An explicitly given path that cannot be read raises the calibration's own one-line error."""
    if path is None:
        path = paths.default_calibration_path()
        if not Path(path).is_file():
            return None
        try:
            from fin_designer.calibration import load_calibration
        except ImportError:
            return None
    else:
        from fin_designer.calibration import load_calibration
    low, high = load_calibration(path).printable_range_Pa
    return float(low), float(high)
