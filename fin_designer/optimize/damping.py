"""The damping a printed fin will have, as the study needs it: one value per printable core.

A printed fin's damping is a property of its material and layup, like its modulus, so a study
with a damping calibration does not search it. :func:`damping_table` lists, for every core
layer count the printer may make (whole-layer skins of at least the printer's minimum, inside the
calibrated range), the modulus that core achieves and the damping ratio the ring-down
calibration measured for it; :meth:`fin_designer.stiffness.ContinuousModulus.to_genes` gives each
design the damping of the core its modulus snaps to. Without a damping calibration the damping
ratio stays a gene, bounded by the sourced range of
:func:`fin_designer.materials.uncalibrated_damping_range`.
"""

from __future__ import annotations

from pathlib import Path

from fin_designer import paths
from fin_designer.materials import uncalibrated_damping_range


def damping_table(calibration, printer=None) -> tuple[tuple[float, float], ...] | None:
    """((achieved modulus Pa, damping ratio), ...) in increasing modulus for every allowed core,
    or None when ``calibration`` has no damping part (or is None)."""
    if not getattr(calibration, "has_damping", False):
        return None
    cores = [c.t_inner_m for c in calibration.allowed_cores(printer)]
    return tuple(sorted({(float(calibration.modulus_at(t)), float(calibration.damping_ratio_at(t))) for t in cores}))


def default_or_given_calibration(path=None):
    """The calibration at ``path``, or the default ``calibration/calibration.toml`` (None when that
    default is absent)."""
    from fin_designer.calibration import load_calibration

    if path is None:
        path = paths.default_calibration_path()
        if not Path(path).is_file():
            return None
    return load_calibration(path)


def study_cores(calibration, printer=None) -> tuple[tuple[int, float, float | None], ...]:
    """The cores a printable-cores study searches: (layers, achieved modulus Pa, calibrated
    damping ratio or None without ring-down data), thinnest first. They are the calibration's
    allowed cores for ``printer`` (:meth:`~fin_designer.calibration.Calibration.allowed_cores`,
    the one printable range of every command) whose modulus lies in Table I's E range
    (below 0.1 GPa lies outside the paper's genome)."""
    from fin_designer.design import GENE_LOWER, GENE_UPPER, gene_index
    from fin_designer.errors import CalibrationError

    e = gene_index("modulus_Pa")
    lo, hi = float(GENE_LOWER[e]), float(GENE_UPPER[e])
    damped = getattr(calibration, "has_damping", False)
    rows = []
    for c in calibration.allowed_cores(printer):
        if lo * (1 - 1e-9) <= c.modulus_achieved_Pa <= hi * (1 + 1e-9):
            z = float(calibration.damping_ratio_at(c.t_inner_m)) if damped else None
            rows.append((int(c.layers), float(c.modulus_achieved_Pa), z))
    if not rows:
        cores = calibration.allowed_cores(printer)
        raise CalibrationError(
            f"no allowed core of the calibration ({cores[0].modulus_achieved_Pa * 1e-9:.3g}-"
            f"{cores[-1].modulus_achieved_Pa * 1e-9:.3g} GPa) lies in Table I's {lo * 1e-9:g}-{hi * 1e-9:g} GPa; "
            "recalibrate or use --no-calibration")
    return tuple(rows)


def study_stiffness(calibration=None, printer=None) -> dict:
    """``run_study`` keywords for the stiffness and damping: the printable cores of
    ``calibration`` (:func:`study_cores`; damping from the cores when it has ring-down data, else the
    damping gene's sourced range), or without a calibration the damping gene's range only (E
    continuous over Table I)."""
    if calibration is None:
        return study_damping(None)
    cores = study_cores(calibration, printer)
    bounds = {} if cores[0][2] is not None else {"damping_bounds": uncalibrated_damping_range()}
    return {"cores": cores, **bounds}


def study_calibration(path=None, *, resuming: bool = False, robot=None, robust_samples: int = 0) -> dict:
    """``run_study`` keywords for `optimize`'s calibration: with ``path=False`` (``--no-calibration``)
    E is continuous over Table I; else the printable cores of the calibration at ``path`` (default
    ``calibration/calibration.toml`` when present; :func:`study_stiffness`), and nothing for a
    resumed study given no ``path`` (it keeps its own). ``robust_samples`` K > 0 adds K and the
    tolerances of ``robot`` (default the shipped one) and that calibration. A calibration made for
    another laminate thickness than the robot's fin is refused: its printable range would bound E
    for fins that cannot be built (export would refuse them all)."""
    from fin_designer.errors import CalibrationError
    from fin_designer.genome import GENE_LOWER, GENE_UPPER, gene_index
    from fin_designer.robot import load_robot

    use = path is not False
    new = use and (path is not None or not resuming)
    cal = default_or_given_calibration(path) if use and (new or robust_samples) else None
    if not use:  # the paper's setting
        i = gene_index("modulus_Pa")
        out = {"modulus_bounds_Pa": (float(GENE_LOWER[i]), float(GENE_UPPER[i])), **study_stiffness(None)}
    elif new:
        h = None if cal is None else (robot if robot is not None else load_robot()).fin_thickness_m
        if h is not None and abs(cal.total_thickness_m - h) > 0.5 * cal.layer_pitch_m:
            raise CalibrationError(
                f"{path or paths.default_calibration_path()} is for a {cal.total_thickness_m * 1e3:.3f} mm laminate "
                f"but the robot's fin is {h * 1e3:.3f} mm thick, so its printable E range does not apply; recalibrate "
                "with specimens of the fin's thickness (check the load-cell thickness column), or pass --no-calibration")
        out = study_stiffness(cal)
    else:
        out = {}
    if robust_samples:
        from fin_designer.robustness import tolerances_for

        tolerances = tolerances_for(robot if robot is not None else load_robot(), None, cal)
        out |= {"robust_samples": int(robust_samples), "robust_tolerances": tolerances}
    return out


def study_damping(calibration=None, printer=None) -> dict:
    """``run_study`` keywords for the damping: the calibration's per-core table when it has a
    damping part, else the sourced range of the damping gene."""
    table = None if calibration is None else damping_table(calibration, printer)
    return {"damping_table": table} if table is not None else {"damping_bounds": uncalibrated_damping_range()}
