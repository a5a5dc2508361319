"""Measured against simulated: the paper's Table II for any set of tank trials.

Per fin: the simulated speed (fast path, :func:`fin_designer.simulate.swim_batch`), the measured
mean, its sample standard deviation and the number of trials, the difference simulated - measured
and the ratio simulated / measured. Summary: mean absolute error, bias (mean of simulated -
measured: > 0 means the model over-predicts), and whether the model ranks the fins as the tank
does (same order, and Spearman's rank correlation).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim_batch
from fin_designer.validate.trials import Trials


@dataclass(frozen=True)
class FinComparison:
    """One row of Table II, SI. ``simulated_*`` are NaN when the model calls the design invalid;
    ``measured_power_W`` is NaN when no trial measured a power."""

    name: str
    simulated_m_s: float
    measured_mean_m_s: float
    measured_sd_m_s: float
    n_trials: int
    difference_m_s: float
    ratio: float
    simulated_power_W: float
    measured_power_W: float
    n_power: int


@dataclass(frozen=True)
class Comparison:
    """Table II and its summary for one trials file (``trials``), one robot profile."""

    rows: tuple[FinComparison, ...]
    mae_m_s: float
    bias_m_s: float
    relative_mae: float
    spearman: float
    rank_agrees: bool | None
    measured_order: tuple[str, ...]
    simulated_order: tuple[str, ...]
    robot: RobotProfile
    trials: Trials

    def as_dict(self) -> dict:
        """JSON-able, SI."""
        return {
            "synthetic": self.trials.synthetic, "trials_file": str(self.trials.path),
            "trials_sha256": self.trials.sha256, "trials_kind": self.trials.kind, "robot": self.robot.as_dict(),
            "fins": [asdict(r) for r in self.rows],
            "summary": {"mae_m_s": self.mae_m_s, "bias_m_s": self.bias_m_s, "relative_mae": self.relative_mae,
                        "spearman": self.spearman, "rank_agrees": self.rank_agrees,
                        "measured_order": list(self.measured_order),
                        "simulated_order": list(self.simulated_order)},
        }


def settings_for(trials: Trials) -> SwimSettings:
    return SwimSettings(duration_s=trials.duration_s, window_s=trials.window_s)


def _order(names, values) -> tuple[str, ...]:
    idx = sorted(range(len(names)), key=lambda i: -values[i])
    return tuple(names[i] for i in idx)


def summarize(names, simulated, measured):
    """(mae, bias, relative mae, spearman, rank agrees, measured order, simulated order) over the
    fins the model calls valid. Rank agreement is None with fewer than two such fins."""
    sim = np.asarray(simulated, dtype=float)
    meas = np.asarray(measured, dtype=float)
    ok = np.isfinite(sim)
    names = [n for n, k in zip(names, ok) if k]
    sim, meas = sim[ok], meas[ok]
    if not names:
        return math.nan, math.nan, math.nan, math.nan, None, (), ()
    diff = sim - meas
    mae = float(np.mean(np.abs(diff)))
    rel = float(np.mean(np.abs(diff) / meas)) if np.all(meas > 0) else math.nan
    m_order, s_order = _order(names, meas), _order(names, sim)
    if len(names) < 2:
        return mae, float(np.mean(diff)), rel, math.nan, None, m_order, s_order
    from scipy.stats import spearmanr

    rho = float(spearmanr(sim, meas).statistic) if np.ptp(sim) > 0 and np.ptp(meas) > 0 else math.nan
    return mae, float(np.mean(diff)), rel, rho, m_order == s_order, m_order, s_order


def compare(trials: Trials, robot: RobotProfile) -> Comparison:
    """Swim every fin of ``trials`` on ``robot`` with the trials' window and build Table II."""
    batch = swim_batch(trials.genes(robot.n_segments), robot, settings_for(trials))
    rows = []
    for i, fin in enumerate(trials.fins):
        sim = float(batch.speed_m_s[i])
        mean = fin.mean_m_s
        rows.append(FinComparison(
            name=fin.name, simulated_m_s=sim, measured_mean_m_s=mean, measured_sd_m_s=fin.sd_m_s,
            n_trials=fin.n, difference_m_s=sim - mean, ratio=sim / mean if mean > 0 else math.nan,
            simulated_power_W=float(batch.power_W[i]),
            measured_power_W=float(np.mean(fin.power_W)) if fin.power_W.size else math.nan,
            n_power=int(fin.power_W.size)))
    mae, bias, rel, rho, agrees, m_order, s_order = summarize(
        [r.name for r in rows], [r.simulated_m_s for r in rows], [r.measured_mean_m_s for r in rows])
    return Comparison(tuple(rows), mae, bias, rel, rho, agrees, m_order, s_order, robot, trials)
