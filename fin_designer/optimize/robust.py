"""``optimize --robust K``: each design evaluated at K tolerance samples, robust statistics optimised.

docs/study.md "Robust studies" states the method. Every offspring is swum at its nominal genes
(the stored evaluation) and at K samples of the tolerances recorded with the study
(``robust_tolerances``, so a resume samples exactly the same); the optimiser sees the
:data:`STATISTICS` of the samples instead of speed and efficiency (an invalid sample swims at
speed 0 and efficiency 0) and a constraint ``robust`` = the fraction of invalid samples.

Common random numbers: the samples' standard draws come from
``default_rng([seed, replicate, generation, ROBUST_STREAM])``, so every design of one replicate's
generation is judged at the same samples (differences between designs are not sampling noise), a
resumed study draws exactly what the uninterrupted one drew, and no draw of the optimiser's own
generator is consumed.
"""

from __future__ import annotations

import numpy as np

from fin_designer.optimize.objectives import objectives_of

ROBUST_STREAM = 18  #: the extra seed word of the robust samples (distinct from the optimiser's draws)
STATISTICS = {"speed": "10th percentile speed", "efficiency": "mean efficiency"}
MAX_ROBUST_SAMPLES = 1000


def robust_columns(settings, robot, genes_by_replicate, generation: int, run_batches):
    """Robust objective values and the invalid fraction of every design, replicate by replicate.

    run_batches(genes, robot) -> Evaluation of ``genes`` on ``robot``, a RobotRows here (the
    runner's executor).
    Returns (p10 speed, mean efficiency, invalid fraction), each an array over all designs in
    the order of ``genes_by_replicate``'s concatenation.
    """
    from fin_designer.robot import RobotRows
    from fin_designer.robustness import Tolerances, draw, perturbed

    spec = settings.problem
    tol = Tolerances.from_dict(spec.robust_tolerances)
    blocks, robots = [], []  # one block of rows per (replicate, sample), each on its sample's robot
    for r, genes in enumerate(genes_by_replicate):
        draws = draw(spec.robust_samples, (settings.seed, r, generation, ROBUST_STREAM), len(tol.fit_fields))
        for g, rob in perturbed(genes, robot, tol, draws):
            blocks.append(g)
            robots.append(rob)
    sizes = [len(b) for b in blocks]
    if not sum(sizes):
        return tuple(np.zeros(0) for _ in range(3))
    ev = run_batches(np.concatenate(blocks), RobotRows(tuple(robots), np.repeat(np.arange(len(robots)), sizes)))
    ok = ev.valid
    speed, eff = np.where(ok, ev.speed_m_s, 0.0), np.where(ok, ev.efficiency, 0.0)
    out, lo, k = [], 0, spec.robust_samples
    for genes in genes_by_replicate:
        m = len(genes)
        hi = lo + k * m
        sp, ef, va = (a[lo:hi].reshape(k, m) for a in (speed, eff, ok))
        out.append((np.percentile(sp, 10, axis=0), ef.mean(axis=0), 1.0 - va.mean(axis=0)))
        lo = hi
    return tuple(np.concatenate([o[j] for o in out]) for j in range(3))


def apply_robust(spec, F: np.ndarray, G: np.ndarray, ev_valid: np.ndarray, stats) -> tuple[np.ndarray, np.ndarray]:
    """F with the robust statistics in place of speed and efficiency (a nominally invalid design
    keeps its fallback) and G with the ``robust`` column (the invalid fraction) filled in."""
    p10, mean_eff, invalid = stats
    F = F.copy()
    for j, o in enumerate(objectives_of(spec.objectives)):
        value = p10 if o.name == "speed" else mean_eff
        F[:, j] = np.where(ev_valid, o.sign * value, F[:, j])
    G = G.copy()
    G[:, spec.constraint_names.index("robust")] = invalid
    return F, G
