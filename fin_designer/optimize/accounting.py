"""Evaluators that charge the servo by another accounting, for the sensitivity study.

The simulator's own accounting is the robot profile's: the window mean of the positive part of
the shaft power (a servo that does not regenerate), or with ``[servo] regenerative = true`` its
signed mean. ``scripts/sensitivity.py`` also compares the mean absolute shaft power (a servo that
pays for negative work as well as positive), and the fin's signed rate of working (the first
implementation's accounting). Each evaluator here follows the evaluator contract of
:mod:`fin_designer.evaluation` and differs from ``swim_batch`` only in ``power_W`` and
``efficiency = effective_power_W / power_W``, and in applying the simulator's power-balance
validity rule (efficiency >= 1, or no power while the fin moves, is outside the model) to that
efficiency.
"""

from __future__ import annotations

import numpy as np


def _recharged(genes, robot, power_of) -> dict[str, np.ndarray]:
    from fin_designer.simulate import swim_batch

    r = swim_batch(genes, robot).as_dict()
    power = power_of(r)
    with np.errstate(invalid="ignore", divide="ignore"):
        eff = np.where(power > 0, r["effective_power_W"] / power, np.inf)
    # the simulator's power-balance rule under this accounting: an efficiency >= 1 or no power
    # while the fin moves is outside the model (docs/model.md section 3, "Validity")
    outside = np.isfinite(r["speed_m_s"]) & ~(eff < 1.0)
    r["violation"] = np.where(outside, np.maximum(r["violation"], 0.5 + 0.5 * np.clip(
        np.nan_to_num(eff - 1.0, nan=1.0, posinf=1.0), 0.0, 1.0)), r["violation"])
    for name in ("speed_m_s", "effective_power_W"):
        r[name] = np.where(outside, np.nan, r[name])
    r["efficiency"] = np.where(outside, np.nan, eff)
    r["power_W"] = np.where(outside, np.nan, power)
    return r


def positive(genes, robot=None):
    """Mean of max(tau dtheta0/dt, 0): a hobby servo (the default accounting)."""
    return _recharged(genes, robot, lambda r: r["shaft_power_positive_W"])


def signed(genes, robot=None):
    """Signed mean shaft power: a servo that returns negative work (regenerative)."""
    return _recharged(genes, robot, lambda r: r["shaft_power_signed_W"])


def absolute(genes, robot=None):
    """Mean |tau dtheta0/dt| = 2 positive - signed: a servo that pays for braking too."""
    return _recharged(genes, robot, lambda r: 2.0 * r["shaft_power_positive_W"] - r["shaft_power_signed_W"])


def fin_signed(genes, robot=None):
    """The fin's signed rate of working (the first implementation's total power)."""
    return _recharged(genes, robot, lambda r: r["fin_power_W"])
