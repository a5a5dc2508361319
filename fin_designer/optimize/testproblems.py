"""Cheap analytic evaluators with known Pareto fronts, for checking the study tooling.

They stand in for the simulator when testing the optimiser wiring, the store, resume and the
executors (which need exercising with thousands of evaluations in seconds). They are NOT fish
physics. They follow the evaluator contract of :mod:`fin_designer.evaluation`.

:func:`zdt1` is ZDT1 (Zitzler, Deb & Thiele, Evolutionary Computation 8(2), 2000) on the genes
scaled to [0, 1] within Table I: f1 = u_A, g = 1 + 9 mean(u_F, u_E, u_zeta), f2 = g (1 -
sqrt(f1 / g)); reported as speed = 1.1 - f1, efficiency = 1.1 - f2, power = 2 mW * f1, so with a
1 mW limit the power constraint cuts the front at f1 = 0.5. L and d do not enter the objectives,
so the geometric constraint 3 d <= L removes no front point. Designs with u_E > 0.9 are
"invalid" (NaN results, violation 10 (u_E - 0.9)), which exercises the invalid-design path
without moving the front (it lies at u_E = 0).
"""

from __future__ import annotations

import numpy as np

from fin_designer.design import GENE_LOWER, GENE_UPPER, gene_index

POWER_SCALE_W = 2.0e-3
INVALID_ABOVE = 0.9
_A, _F, _E, _Z = (gene_index(n) for n in ("amplitude_rad", "frequency_Hz", "modulus_Pa", "damping_ratio"))


def zdt1(genes, robot=None) -> dict[str, np.ndarray]:
    """ZDT1 in the fin genome (see the module doc); genes (n, 6) SI -> dict of (n,) arrays. A
    graded study's rows (n, 6 + 2 (N - 1)) are read by their first six genes (segment 1's core)."""
    genes = np.asarray(genes, dtype=float)[:, :len(GENE_LOWER)]
    u = (genes - GENE_LOWER) / (GENE_UPPER - GENE_LOWER)
    f1 = u[:, _A]
    g = 1.0 + 9.0 * np.mean(u[:, [_F, _E, _Z]], axis=1)
    f2 = g * (1.0 - np.sqrt(f1 / g))
    invalid = u[:, _E] > INVALID_ABOVE
    nan = np.where(invalid, np.nan, 1.0)
    return {
        "speed_m_s": (1.1 - f1) * nan,
        "efficiency": (1.1 - f2) * nan,
        "power_W": POWER_SCALE_W * f1 * nan,
        "violation": np.where(invalid, 10.0 * (u[:, _E] - INVALID_ABOVE), 0.0),
    }


def zdt1_hypervolume(f1_max: float = 0.5, ref: float = 1.1) -> float:
    """Exact hypervolume of ZDT1's front f2 = 1 - sqrt(f1), 0 <= f1 <= f1_max, reference (ref, ref).

    Integral of (ref - 1 + sqrt f1) over [0, f1_max] plus the rectangle right of the front's end.
    """
    strip = (ref - 1.0) * f1_max + (2.0 / 3.0) * f1_max ** 1.5
    return strip + (ref - f1_max) * (ref - 1.0 + np.sqrt(f1_max))


def power_law(genes, robot=None) -> dict[str, np.ndarray]:
    """Speed bought with power, for checking the MAX_POWER fit: with u the genes scaled to [0, 1],
    speed = 0.1 m/s * sqrt(u_A), power = 2 mW * u_A * (1 + u_F), efficiency = 1 - u_A / 2.
    The least power for a speed v is at u_F = 0: P(v) = 2 mW (v / 0.1 m/s)^2."""
    genes = np.asarray(genes, dtype=float)[:, :len(GENE_LOWER)]
    u = (genes - GENE_LOWER) / (GENE_UPPER - GENE_LOWER)
    return {
        "speed_m_s": 0.1 * np.sqrt(u[:, _A]),
        "efficiency": 1.0 - u[:, _A] / 2.0,
        "power_W": POWER_SCALE_W * u[:, _A] * (1.0 + u[:, _F]),
        "violation": np.zeros(len(genes)),
    }
