"""Where designs fold: the largest joint angle reached vs. whether a 0.1 % neighbour folds.

    python scripts/fold_margin.py [--per-fin 800] [--spread 0.08] [--neighbours 8] [--seed 7]

Around each fin of the shipped solutions file (studies/paper/solutions.toml), draws --per-fin
designs with every gene perturbed by a normal --spread (relative), keeps the valid ones, and swims
--neighbours neighbours of each 0.1 % away (normal, every gene). Prints, per band of the largest
joint angle a design reaches, how many designs have at least one folding neighbour. The margin of
fin_designer/optimize/margin.py (DEFAULT_JOINT_MARGIN_RAD) comes from this table (docs/study.md,
"Margin from the fold cliff"). About 30 000 swims: 1-2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-fin", type=int, default=800)
    ap.add_argument("--spread", type=float, default=0.08)
    ap.add_argument("--neighbours", type=int, default=8)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)

    from fin_designer.design import GENE_LOWER, GENE_UPPER
    from fin_designer.simulate import swim_batch
    from fin_designer.optimize.solutions import load_solutions

    rng = np.random.default_rng(args.seed)
    base = np.array([s.design.to_genes() for s in load_solutions().solutions])
    genes = np.concatenate([b * (1 + args.spread * rng.standard_normal((args.per_fin, 6))) for b in base])
    genes = np.clip(genes, GENE_LOWER, GENE_UPPER)
    nominal = swim_batch(genes)
    valid = np.asarray(nominal.valid)
    genes, q = genes[valid], np.asarray(nominal.max_joint_angle_rad)[valid]
    folding = np.zeros(len(genes))
    for _ in range(args.neighbours):
        folding += ~np.asarray(swim_batch(genes * (1 + 0.001 * rng.standard_normal(genes.shape))).valid)
    folding /= args.neighbours
    print(f"{len(genes)} valid designs of {len(valid)}, {args.neighbours} neighbours 0.1 % away each")
    print("| largest joint angle rad | designs | with a folding neighbour | neighbours that fold |")
    print("|---|---|---|---|")
    edges = [0, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.8, 1.0, np.pi / 2]
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (q >= lo) & (q < hi)
        if m.any():
            print(f"| {lo:.2f}-{hi:.2f} | {int(m.sum())} | {np.mean(folding[m] > 0):.1%} | {folding[m].mean():.1%} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
