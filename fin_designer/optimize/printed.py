"""The part that gets printed, and what it swims like: a design's modulus and damping snapped to the
calibration's allowed cores.

The printer makes only the calibration's allowed cores (:meth:`~fin_designer.calibration.Calibration.allowed_cores`,
the one printable range of every command). A design's printed part has the core nearest its
modulus (the export's snapping rule) at that core's calibrated modulus and, when the calibration
has ring-down data, its calibrated damping ratio. A printable-cores study evaluates only such parts;
for a continuous-E study (or genes typed by hand) :func:`predict_printed` simulates the printed
parts so that every prediction a user sees is of the part that gets printed.
"""

from __future__ import annotations

import numpy as np

from fin_designer.genome import DAMPING, MODULUS, Layout
from fin_designer.stiffness import nearest


def printed_genes(genes: np.ndarray, calibration, printer=None,
                  layout: Layout = Layout()) -> tuple[np.ndarray, np.ndarray]:
    """(the printed parts' genes, their (root) core layer counts (n,)) for design ``genes`` (n, ``layout.width``),
    SI: E the nearest allowed core's calibrated modulus, zeta that core's calibrated damping (the
    design's own without ring-down data). Rows of a graded ``layout`` have every segment snapped
    so: each step of the core is one allowed core."""
    genes = layout.check(genes).copy()
    cores = calibration.allowed_cores(printer)
    E = np.array([c.modulus_achieved_Pa for c in cores])
    Z = (np.array([float(calibration.damping_ratio_at(c.t_inner_m)) for c in cores])
         if getattr(calibration, "has_damping", False) else None)
    pairs = zip(layout.family_columns(MODULUS), layout.family_columns(DAMPING))
    root = None
    for e_col, z_col in pairs:
        k = nearest(E, genes[:, e_col])
        root = k if root is None else root
        genes[:, e_col] = E[k]
        if Z is not None:
            genes[:, z_col] = Z[k]
    return genes, np.array([c.layers for c in cores])[root]


def predict_printed(genes: np.ndarray, robot, calibration, printer=None, evaluator: str | None = None,
                    layout: Layout = Layout()):
    """(printed genes, core layers, :class:`~fin_designer.evaluation.Evaluation` of the
    printed parts) for design ``genes`` (n, ``layout.width``); each distinct printed part is simulated once."""
    from fin_designer.evaluation import DEFAULT_EVALUATOR, evaluate_batch

    printed, layers = printed_genes(genes, calibration, printer, layout)
    unique, inverse = np.unique(printed, axis=0, return_inverse=True)
    ev = evaluate_batch(evaluator or DEFAULT_EVALUATOR, robot, unique)
    return printed, layers, ev.take(np.asarray(inverse).reshape(-1))


def printed_design(solution, calibration=None, printer=None):
    """The FinDesign that gets printed for a named ``solution``: its own genes when they are a
    printed part already (``[solutions.part] core_layers``: a printable-cores study or select's
    printed parts), else its printed part on ``calibration`` (default ``calibration/calibration.toml``;
    the genes unchanged when there is none)."""
    from fin_designer.design import FinDesign

    if solution.part.names_core:
        return solution.design
    if calibration is None:
        from fin_designer.optimize.damping import default_or_given_calibration

        calibration = default_or_given_calibration(None)
        if calibration is None:
            return solution.design
    genes, _ = printed_genes(solution.design.to_genes()[None, :], calibration, printer, solution.design.layout)
    return FinDesign.from_genes(genes[0], solution.design.layout)
