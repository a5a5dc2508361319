"""A simulated lab: does `fin-designer plan` pin the model faster than printing the named fins?

A hidden "true" robot (the shipped profile with body.drag_coefficient and fin.crossflow_drag_coefficient
changed, --truth) swims every trial; each trial's speed and power carry independent log-normal
trial-to-trial factors (speed sd 3 %, power sd 5 %). Rounds of

    choose trials -> swim (the truth, with noise) -> fit (validate --fit on every trial so far, from
    the shipped profile) -> optimise (a small study on the fitted profile) -> name fins (select)

for strategies at equal prints and swims per round:

    paper    print the named fins, swim each at its design gait (swims / prints trials each)
    random   print --prints fins drawn from the current front, swim random printed fins at random
             servo-range gaits (2 trials per drawn condition)
    plan     `plan` (D-optimal) over the printed fins and the current front, --prints, --swims
    plan/2   `plan` with half the swims

After each round: the coefficients' standard errors and their error against the truth; the fitted
model's rms relative speed error on held-out fins (random printable genomes, noise-free truth); the
true speed of the re-optimised Fin1 against the fastest feasible fin of a study of the same size on
the true robot (regret %; negative: the small reference study found less), and whether Fin1 keeps
the power limit on the truth.

    python scripts/plan_lab.py --out lab/ [--labs 3 --rounds 2 --prints 4 --swims 16 --population 80 --generations 40]

Writes lab/plan_lab.json, lab/plan_lab.md (the table) and lab/plan_lab.png. SYNTHETIC: no tank.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
import time
from msgspec.structs import replace  # RobotProfile is a msgspec struct
from pathlib import Path

import numpy as np

FIT = "body.drag_coefficient,fin.crossflow_drag_coefficient"
HEAD = "fin,trial,amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio,speed_cm_s,power_W"


def trials_csv(rows) -> str:
    """rows: (fin, trial, genes SI, speed m/s, power W) -> a trials file (six-gene columns)."""
    out = ["# SYNTHETIC trials of scripts/plan_lab.py (the hidden true robot, with noise)", HEAD]
    for fin, trial, g, v, p in rows:
        g = [float(x) for x in g]
        out.append(f"{fin},{trial},{g[0]!r},{g[1]!r},{g[2] * 100!r},{g[3] * 100!r},{g[4] * 1e-9!r},{g[5]!r},"
                   f"{v * 100:.6g},{p:.6e}")
    return "\n".join(out) + "\n"


class Lab:
    def __init__(self, args, work: Path):
        from fin_designer.robot import load_robot
        from fin_designer.profile_keys import field_of

        self.args, self.work = args, work
        self.base = load_robot()
        self.truth_values = dict(zip(FIT.split(","), args.truth))
        self.truth = replace(self.base, name="hidden-truth",
                             **{field_of(self.base, k): v for k, v in self.truth_values.items()})
        self.rng_master = np.random.default_rng(args.seed)
        self.held_out = self._held_out(20)
        self.studies = 0

    # -- the tank
    def swim(self, genes, rng):
        from fin_designer.simulate import swim_batch

        b = swim_batch(np.asarray(genes), self.truth)
        v = b.speed_m_s * np.exp(rng.normal(0, self.args.speed_sd, len(genes)))
        p = b.power_W * np.exp(rng.normal(0, self.args.power_sd, len(genes)))
        return v, p

    def _held_out(self, n):
        from fin_designer.calibration import load_calibration
        from fin_designer.design import GENE_LOWER, GENE_UPPER
        from fin_designer.optimize.printed import printed_genes
        from fin_designer.simulate import swim_batch

        rng = np.random.default_rng(12345)
        g = GENE_LOWER + (GENE_UPPER - GENE_LOWER) * rng.random((3 * n, 6))
        g[:, 0] *= np.minimum(1.0, 6.2 / (2 * math.pi * g[:, 0] * g[:, 1]))  # inside the servo's speed
        g, _ = printed_genes(g, load_calibration())
        v = swim_batch(g, self.truth).speed_m_s
        keep = np.flatnonzero(np.isfinite(v) & (v > 0.005))[:n]
        return g[keep], v[keep]

    # -- optimise and name
    def optimise(self, robot, tag: str, seed: int):
        from fin_designer.optimize.damping import default_or_given_calibration, study_stiffness
        from fin_designer.optimize.front import combined_front, front_csv_text
        from fin_designer.optimize.runner import run_study

        d = self.work / f"study-{tag}"
        shutil.rmtree(d, ignore_errors=True)
        run_study(d, population=self.args.population, generations=self.args.generations, replicates=1, seed=seed,
                  workers=1, robot=robot, progress=False, **study_stiffness(default_or_given_calibration(None)))
        self.studies += 1
        front = combined_front(d)
        c = front.columns
        genes = np.column_stack([c[n] for n in front.gene_names])
        # candidates for the next prints: the front, ids made unique across studies
        text = front_csv_text(front).splitlines()
        offset = self.studies * 10_000_000
        lines = [text[0]] + [f"{int(r.split(',', 1)[0]) + offset},{r.split(',', 1)[1]}" for r in text[1:]]
        (d / "candidates.csv").write_text("\n".join(lines) + "\n")
        return {"genes": genes, "speed": c["speed_m_s"], "power": c["power_W"],
                "ids": c["id"].astype(int) + offset, "candidates": d / "candidates.csv", "dir": d}

    def named(self, study, count=4):
        """Fin1..Fin4: select's rule without its robustness check (time): Fin1 the fastest front design."""
        from fin_designer.optimize.select import select_solutions

        sols, _, _ = select_solutions(study["dir"], count=count, robust=False, record_as=None,
                                      out=study["dir"] / "solutions.toml", force=True)
        return sols

    # -- fit
    def fit(self, rows, start=None):
        from fin_designer.validate.fit import FitError, fit_profile
        from fin_designer.profile_keys import parse_names
        from fin_designer.validate.trials import read_trials

        path = self.work / "fit-trials.csv"
        path.write_text(trials_csv(rows))
        tr = read_trials(path)
        problem = None
        for robot in ([start] if start is not None else []) + [self.base]:  # validate --fit --robot <last fit>
            try:
                return fit_profile(tr, robot, parse_names(robot, FIT), leave_one_out=False), None
            except FitError as exc:
                problem = problem or str(exc)
        return None, problem

    def fin1_true(self, genes):
        """(true speed, true power, throttled) of Fin1: at its design gait when it keeps the true robot's
        power limit, else at the largest amplitude (same frequency) that does (a lab turns the amplitude
        down), searched on 41 amplitudes down to half."""
        from fin_designer.simulate import swim_batch

        b = swim_batch(genes[None, :], self.truth)
        v, p = float(b.speed_m_s[0]), float(b.power_W[0])
        if math.isfinite(v) and p <= self.truth.max_power_W:
            return v, p, False
        g = np.repeat(genes[None, :], 41, axis=0)
        g[:, 0] = genes[0] * np.linspace(1.0, 0.5, 41)
        b = swim_batch(g, self.truth)
        ok = np.flatnonzero(np.isfinite(b.speed_m_s) & (b.power_W <= self.truth.max_power_W))
        if not ok.size:
            return math.nan, math.nan, True
        return float(b.speed_m_s[ok[0]]), float(b.power_W[ok[0]]), True


def run(args):
    from fin_designer.simulate import swim_batch
    from fin_designer.validate.plan import gait_grid, plan_trials

    t0 = time.time()
    work = Path(tempfile.mkdtemp(prefix="plan-lab-"))
    lab = Lab(args, work)
    print(f"truth: {lab.truth_values}; held-out fins {len(lab.held_out[1])}; work {work}", flush=True)
    best_true = args.reference_m_s
    start = lab.optimise(lab.base, "shipped", seed=args.seed)  # round 1's named fins: the shipped profile's
    start_named = lab.named(start)
    grid = gait_grid(lab.base, args.gaits)
    # the same study (size and seed) on the true robot: what a perfect model would have named as Fin1
    oracle = {}
    for rnd in range(1, args.rounds + 1):
        o = lab.optimise(lab.truth, f"oracle-{rnd}", seed=args.seed + rnd)
        oracle[rnd] = lab.fin1_true(lab.named(o).solutions[0].design.to_genes())[0]
    strategies = {"paper": args.swims, "random": args.swims, "plan": args.swims, "plan/2": max(2, args.swims // 2)}
    results = {s: [] for s in strategies}
    for name, swims in strategies.items():
        rng = np.random.default_rng([args.seed, list(strategies).index(name)])
        rows, printed = [], {}           # printed: fin -> part genes at its design gait
        named, study = start_named, start
        last_fit = None
        for rnd in range(1, args.rounds + 1):
            new = []                      # (fin, genes) trials this round
            if name == "paper":
                per = max(1, swims // max(1, len(named.solutions)))
                for s in named.solutions[:args.prints]:
                    fin = f"R{rnd}{s.name}"
                    printed[fin] = s.design.to_genes()
                    new += [(fin, printed[fin])] * per
            elif name == "random":
                ids = rng.choice(len(study["ids"]), size=min(args.prints, len(study["ids"])), replace=False)
                for i in ids:
                    printed[f"F{study['ids'][i]}"] = study["genes"][i]
                fins = list(printed)
                model = last_fit or lab.base
                while len(new) < swims:
                    fin = fins[rng.integers(len(fins))]
                    g = printed[fin].copy()
                    if rng.random() < 0.8:
                        g[0], g[1] = grid[rng.integers(len(grid))]
                    if not np.isfinite(swim_batch(g[None, :], model).speed_m_s[0]):
                        continue  # a lab would not swim a gait the current model says folds the fin
                    new += [(fin, g)] * min(2, swims - len(new))
            else:
                tpath = work / f"{name.replace('/', '_')}-trials.csv"
                if rows:
                    tpath.write_text(trials_csv(rows))
                p = plan_trials(fit=FIT, robot=last_fit or lab.base, trials=tpath if rows else None, candidates=study["candidates"], prints=args.prints,
                                swims=swims, gaits=args.gaits, max_candidates=args.candidates)
                for t in p.trials:
                    printed.setdefault(t.fin, np.array(t.genes))
                    new.append((t.fin, np.array(t.genes)))
            # swim: the truth, with noise
            v, pw = lab.swim(np.array([g for _, g in new]), rng)
            count: dict[tuple, int] = {}
            for r in rows:
                key = (r[0], round(r[2][0], 12), round(r[2][1], 12))
                count[key] = max(count.get(key, 0), r[1])
            for (fin, g), vi, pi in zip(new, v, pw):
                key = (fin, round(g[0], 12), round(g[1], 12))
                count[key] = count.get(key, 0) + 1
                rows.append((fin, count[key], np.asarray(g, dtype=float), float(vi), float(pi)))
            fit, problem = lab.fit(rows, start=last_fit)
            rec = {"round": rnd, "prints": len(printed), "swims": len(rows), "conditions": len(count)}
            if fit is None:
                rec.update(problem=problem)
                results[name].append(rec)
                print(f"{name} round {rnd}: fit refused: {problem}", flush=True)
                continue
            coef = {c.name: {"value": c.value, "se": c.se, "error": c.value - lab.truth_values[c.name],
                             "z": (c.value - lab.truth_values[c.name]) / c.se} for c in fit.coefficients}
            vh = swim_batch(lab.held_out[0], fit.robot).speed_m_s
            held = float(np.sqrt(np.nanmean(((vh - lab.held_out[1]) / lab.held_out[1]) ** 2)))
            last_fit = replace(fit.robot, fit_coefficients=(), fit_covariance=(), name=lab.base.name)
            study = lab.optimise(replace(fit.robot, fit_coefficients=(), fit_covariance=()), f"{name}-{rnd}".replace("/", "_"),
                                 seed=args.seed + rnd)
            named = lab.named(study)
            fin1 = named.solutions[0].design.to_genes()
            v1, p1, throttled = lab.fin1_true(fin1)
            rec.update(coefficients=coef, held_out_rms_rel=held, fin1_true_speed_m_s=v1, fin1_true_power_W=p1,
                       fin1_feasible_on_truth=not throttled, fin1_throttled=throttled,
                       regret=1.0 - v1 / best_true if math.isfinite(v1) else math.nan, chi2=fit.chi2, dof=fit.dof,
                       oracle_fin1_true_speed_m_s=oracle[rnd],
                       model_regret=1.0 - v1 / oracle[rnd] if math.isfinite(v1) else math.nan)
            results[name].append(rec)
            print(f"{name} round {rnd}: swims {len(rows)}, prints {len(printed)}; "
                  + "; ".join(f"{k.split('.')[1]} {c['value']:.4f} +- {c['se']:.4f} (err {c['error']:+.4f})"
                              for k, c in coef.items())
                  + f"; held-out rms {held:.2%}; Fin1 true {v1 * 100:.3f} cm/s, regret {rec['regret']:.2%}"
                  + ("" if rec["fin1_feasible_on_truth"] else " (over the true power limit: amplitude turned down)")
                  + f" [{time.time() - t0:.0f} s]", flush=True)
    # the best the true robot allows, as far as known: the reference study's fastest feasible fin, or any
    # strategy's Fin1 that is faster on the truth and keeps its power limit there
    found = [r["fin1_true_speed_m_s"] for recs in results.values() for r in recs
             if math.isfinite(r.get("fin1_true_speed_m_s", math.nan))]
    best = max([best_true, *found])
    for recs in results.values():
        for r in recs:
            if "fin1_true_speed_m_s" in r:
                r["regret"] = 1.0 - r["fin1_true_speed_m_s"] / best
    out = {"settings": vars(args) | {"truth": lab.truth_values, "held_out": int(len(lab.held_out[1]))},
           "reference_study_best_m_s": best_true, "results": results,
           "elapsed_s": time.time() - t0}
    shutil.rmtree(work, ignore_errors=True)
    return out


def _mean(recs, get):
    vals = [get(r) for r in recs if "coefficients" in r]
    return float(np.mean(vals)) if vals else math.nan


def aggregate(labs) -> dict:
    """Per strategy and round, over the lab seeds: means of the standard errors, |error|, |z| > 3 counts,
    held-out rms, regret; swims and prints."""
    names = FIT.split(",")
    out = {}
    for s in labs[0]["results"]:
        rows = []
        for k in range(len(labs[0]["results"][s])):
            recs = [lab["results"][s][k] for lab in labs]
            ok = [r for r in recs if "coefficients" in r]
            row = {"round": k + 1, "swims": recs[0]["swims"], "prints": float(np.mean([r["prints"] for r in recs])),
                   "fits": len(ok), "labs": len(recs),
                   "held_out_rms_rel": _mean(ok, lambda r: r["held_out_rms_rel"]),
                   "regret": _mean(ok, lambda r: r["regret"]),
                   "regret_max": max((r["regret"] for r in ok), default=math.nan),
                   "model_regret": _mean(ok, lambda r: r["model_regret"]),
                   "model_regret_max": max((r["model_regret"] for r in ok), default=math.nan),
                   "over_power": sum(1 for r in ok if r["fin1_throttled"])}
            for n in names:
                row[n] = {"se": _mean(ok, lambda r: r["coefficients"][n]["se"]),
                          "abs_error": _mean(ok, lambda r: abs(r["coefficients"][n]["error"])),
                          "beyond_3se": sum(1 for r in ok if abs(r["coefficients"][n]["z"]) > 3)}
            rows.append(row)
        out[s] = rows
    return out


def table(agg, n_labs: int) -> str:
    names = FIT.split(",")
    lines = [f"| strategy | round | swims | prints | C_D se | C_D abs error | C_f se | C_f abs error | fits > 3 se off "
             f"| held-out speed rms | Fin1 regret (max) | Fin1 regret against the same study on the truth (max) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s, rows in agg.items():
        for r in rows:
            c = [r[n] for n in names]
            off = sum(x["beyond_3se"] for x in c)
            lines.append(f"| {s} | {r['round']} | {r['swims']} | {r['prints']:.1f} | {c[0]['se']:.4f} | "
                         f"{c[0]['abs_error']:.4f} | {c[1]['se']:.4f} | {c[1]['abs_error']:.4f} | {off} of "
                         f"{2 * r['fits']} | {r['held_out_rms_rel'] * 100:.2f} % | {r['regret'] * 100:.2f} % "
                         f"({r['regret_max'] * 100:.2f} %)" + (f", {r['over_power']} throttled" if r["over_power"] else "")
                         + f" | {r['model_regret'] * 100:.2f} % ({r['model_regret_max'] * 100:.2f} %) |")
    return "\n".join(lines) + f"\n\n(means over {n_labs} lab seeds; 'fits': fits that ran; 'throttled': Fin1 needed more than the true power limit and was swum at the largest amplitude within it)\n"


def figure(agg, truth, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = FIT.split(",")
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    for s, rows in agg.items():
        sw = [r["swims"] for r in rows]
        for j, n in enumerate(names):
            axes[j].plot(sw, [r[n]["se"] / truth[n] * 100 for r in rows], "o-", label=s)
            axes[j].plot(sw, [r[n]["abs_error"] / truth[n] * 100 for r in rows], "x:", color=axes[j].lines[-1].get_color())
        axes[2].plot(sw, [r["held_out_rms_rel"] * 100 for r in rows], "o-", label=s)
        axes[3].plot(sw, [r["regret"] * 100 for r in rows], "o-", label=s)
        axes[3].plot(sw, [r["model_regret"] * 100 for r in rows], "x:", color=axes[3].lines[-1].get_color())
    for ax, t in zip(axes, ["C_D: se (o) and |error| (x), % of truth", "C_f: se (o) and |error| (x), % of truth",
                            "held-out speed rms error, %",
                            "Fin1 regret, %: best known (o), same study on truth (x)"]):
        ax.set_title(t, fontsize=9)
        ax.set_xlabel("swims so far")
        ax.grid(alpha=0.3)
    axes[0].set_yscale("log")
    axes[1].set_yscale("log")
    axes[2].legend(fontsize=8)
    fig.suptitle("SYNTHETIC simulated lab (scripts/plan_lab.py): hidden true robot, trial noise speed sd 3 %, power sd 5 %",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="lab", help="directory for plan_lab.json, .md, .png")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--prints", type=int, default=4)
    ap.add_argument("--swims", type=int, default=16)
    ap.add_argument("--population", type=int, default=80)
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--gaits", default="3x3")
    ap.add_argument("--candidates", type=int, default=12, help="front fins plan considers for new prints")
    ap.add_argument("--truth", type=float, nargs=2, default=(0.45, 0.5), metavar=("C_D", "C_f"))
    ap.add_argument("--speed-sd", type=float, default=0.03)
    ap.add_argument("--power-sd", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=28)
    ap.add_argument("--labs", type=int, default=3, help="independent labs (seeds seed, seed+1, ...) averaged")
    ap.add_argument("--ref-population", type=int, default=160, help="the reference study on the true robot")
    ap.add_argument("--ref-generations", type=int, default=120)
    args = ap.parse_args(argv)
    t0 = time.time()
    work = Path(tempfile.mkdtemp(prefix="plan-lab-ref-"))
    lab = Lab(args, work)
    ref_args = argparse.Namespace(**vars(args))
    lab.args = argparse.Namespace(**(vars(args) | {"population": args.ref_population,
                                                   "generations": args.ref_generations}))
    ref = lab.optimise(lab.truth, "truth", seed=args.seed + 999)
    args.reference_m_s = float(np.max(ref["speed"][np.isfinite(ref["speed"])]))
    shutil.rmtree(work, ignore_errors=True)
    print(f"reference: fastest feasible fin of a {args.ref_population}x{args.ref_generations}x1 study on the true "
          f"robot {args.reference_m_s * 100:.3f} cm/s ({time.time() - t0:.0f} s)", flush=True)
    del ref_args
    labs = []
    for k in range(args.labs):
        labs.append(run(replace_seed(args, args.seed + k)))
    # the best the true robot is known to allow: the reference study's fastest feasible fin, or any lab's
    # Fin1 on the truth within its power limit (throttled if need be), if faster
    best = max([args.reference_m_s] + [r["fin1_true_speed_m_s"] for lab in labs for recs in lab["results"].values()
                                       for r in recs if math.isfinite(r.get("fin1_true_speed_m_s", math.nan))])
    for lab in labs:
        lab["best_true_speed_m_s"] = best
        for recs in lab["results"].values():
            for r in recs:
                if "fin1_true_speed_m_s" in r:
                    r["regret"] = 1.0 - r["fin1_true_speed_m_s"] / best
    print(f"best known on the true robot: {best * 100:.3f} cm/s")
    agg = aggregate(labs)
    d = Path(args.out)
    d.mkdir(parents=True, exist_ok=True)
    out = {"settings": vars(args), "aggregate": agg, "labs": labs, "elapsed_s": time.time() - t0}
    (d / "plan_lab.json").write_text(json.dumps(out, indent=1, default=float))
    (d / "plan_lab.md").write_text(table(agg, len(labs)))
    figure(agg, labs[0]["settings"]["truth"], d / "plan_lab.png")
    print(table(agg, len(labs)))
    print(f"wrote {d}/plan_lab.json, plan_lab.md, plan_lab.png ({out['elapsed_s']:.0f} s)")


def replace_seed(args, seed):
    a = argparse.Namespace(**vars(args))
    a.seed = seed
    return a


if __name__ == "__main__":
    main()
