"""``select``'s robustness check: name only fins whose prediction survives their tolerances.

:class:`RobustCheck` evaluates a candidate's :class:`~fin_designer.robustness.Robustness` when
``select`` is about to name it (lazily: the named fins are a handful of a front's hundreds) and
applies the :class:`~fin_designer.robustness.RobustRule`; a candidate that fails is skipped, with
its numbers, and the next one taken. :meth:`RobustCheck.first` swims a pick's candidates in
doubling batches up to :data:`MAX_BATCH` with the same result as one at a time. The robot is the
study's stored profile; the tolerances are those of that robot, the calibration's printer and
the calibration (:func:`fin_designer.robustness.tolerances_for`). The default rule
(:data:`DEFAULT_RULE`: no invalid sample, a 10th percentile speed within 10 % of the
prediction), the batches and why 10 % and not 5 %: docs/robustness.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fin_designer.design import FinDesign
from fin_designer.evaluation import DEFAULT_EVALUATOR
from fin_designer.genome import Layout
from fin_designer.optimize.damping import default_or_given_calibration
from fin_designer.robustness import DEFAULT_SAMPLES, DEFAULT_SEED, Robustness, RobustRule, robustness_batch

DEFAULT_RULE = RobustRule(max_invalid_fraction=0.0, max_speed_drop=0.10)
MAX_BATCH = 8  #: most candidates swum together in one pick's walk (the batch doubles up to it)


@dataclass
class RobustCheck:
    """The rule, its samples and the context it evaluates candidates in (a mutable cache)."""

    rule: RobustRule = DEFAULT_RULE
    samples: int = DEFAULT_SAMPLES
    seed: int = DEFAULT_SEED
    calibration: object = "auto"  # a Calibration, None (1 % of E and zeta) or "auto" (the default file)
    robot: object = None
    evaluate: object = None  # the study's evaluator (None: swim_batch)
    genes: np.ndarray | None = None
    nominal_speed_m_s: np.ndarray | None = None
    results: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)

    def accept(self, i: int) -> bool:
        rob = self._robustness(i)
        why = self.rule.failure(rob, float(self.nominal_speed_m_s[i]))
        if why is not None:
            layout = Layout.of_row(self.genes.shape[1], self.robot.n_segments)
            self.skipped.append({"design": FinDesign.from_genes(self.genes[i], layout).as_dict(),
                                 "speed_m_s": float(self.nominal_speed_m_s[i]), "reason": why,
                                 "robustness": rob.as_dict()})
        return why is None

    def first(self, candidates) -> int | None:
        """The first of ``candidates`` (indices, in the order they would be named) that passes the
        rule, the ones before it recorded as skipped; ``None`` when none passes. Swims ahead of
        the walk in doubling batches (module doc)."""
        candidates = [int(i) for i in candidates]
        batch = 1
        for pos, i in enumerate(candidates):
            if i not in self.results:
                ahead = [j for j in candidates[pos:] if j not in self.results][:batch]
                self._evaluate(ahead)
                batch = min(2 * batch, MAX_BATCH)
            if self.accept(i):
                return i
        return None

    def _evaluate(self, indices: list[int]) -> None:
        rob = robustness_batch(self.genes[indices], self.robot, samples=self.samples, seed=self.seed,
                               calibration=self.calibration, evaluate=self.evaluate)
        self.results.update(zip(indices, rob))

    def _robustness(self, i: int) -> Robustness:
        if i not in self.results:
            self._evaluate([i])
        return self.results[i]

    def robustness_of(self, i: int) -> dict:
        return self._robustness(i).as_toml_dict()

    def report(self) -> dict:
        return {"robust_rule": self.rule.text(), "robust_samples": self.samples, "robust_seed": self.seed,
                "skipped": list(self.skipped)}

    def header(self) -> str:
        return (f"Every fin is {self.rule.text()} over {self.samples} tolerance samples (seed {self.seed}; "
                f"[solutions.robustness], fin_designer/robustness.py); {len(self.skipped)} candidate(s) skipped.")


def robust_check(robust, front, genes, nominal_speed_m_s) -> RobustCheck | None:
    """The check ``select`` uses for ``robust`` (True: defaults; a RobustCheck; False/None: none),
    bound to the study of ``front`` and its candidates. A study whose evaluator is not the swimming
    model (an analytic test problem) gets no check unless the RobustCheck names an ``evaluate``."""
    if robust is False or robust is None:
        return None
    check = RobustCheck() if robust is True else robust
    if check.robot is None:
        check.robot = front.robot
    if check.evaluate is None and front.settings.evaluator != DEFAULT_EVALUATOR:
        return None  # tolerances are of a printed, swum fin: a study of another model (a test problem) has none
    if isinstance(check.calibration, str):
        check.calibration = default_or_given_calibration()
    check.genes = np.asarray(genes, float)
    check.nominal_speed_m_s = np.asarray(nominal_speed_m_s, float)
    check.results, check.skipped = {}, []
    return check


def skipped_lines(report: dict) -> list[str]:
    """One line per skipped candidate, for the CLI."""
    out = []
    for s in report.get("skipped", []):
        d = s["design"]
        out.append(f"skipped: L {d['length_m'] * 100:.2f} cm, d {d['height_m'] * 100:.2f} cm, E "
                   f"{d['modulus_Pa'] / 1e9:.4g} GPa, A {d['amplitude_rad']:.3f} rad, F {d['frequency_Hz']:.3f} Hz "
                   f"({s['speed_m_s'] * 100:.2f} cm/s predicted): {s['reason']}")
    return out


def robustness_columns(sol) -> dict:
    """Display values of a named fin's robustness (percent, cm/s) for tables; NaN when absent."""
    r = sol.robustness
    return {"invalid_pct": 100 * r.get("invalid_fraction", math.nan),
            "speed_p10_cm_s": 100 * r.get("speed_m_s_p10", math.nan)}
