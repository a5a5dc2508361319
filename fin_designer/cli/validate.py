"""`fin-designer validate`: tank trials against the model (Table II), and a robot profile fitted to them."""

from __future__ import annotations

import math

from fin_designer.cli._common import add_force, add_robot, add_solutions, invoked_command, path, print_json, table

NAME = "validate"
ORDER = 75
HELP = "compare tank trials with the model (Table II); --fit robot coefficients to them"
DESCRIPTION = (
    "Read tank trials (CSV: fin, trial, speed_cm_s [, power_W]; or video tracks fin, trial, t_s, x_mm, y_mm, "
    "reduced to the speed over the final 5 s of a 10 s swim from rest), swim the same fins in the model and "
    "print the paper's Table II for them: simulated speed, measured mean, sd, trials, difference and ratio, "
    "then mean absolute error, bias and whether the ranking agrees. --fit NAME[,NAME...] fits robot-profile "
    "coefficients (e.g. body.drag_coefficient) by bounded least squares and --out FILE writes the fitted "
    "profile, which optimize --robot FILE takes as is. docs/validation.md."
)


def add_arguments(parser):
    parser.add_argument("trials", type=path, metavar="TRIALS.csv", help="tank trials: speeds or video tracks (units in the "
                        "column names: speed_cm_s, t_s, x_mm, y_mm, power_W)")
    add_solutions(parser, "solutions file the fin names are looked up in, each fin its printed part (a graded "
                  "fin's cores, a planform's heights)")
    add_robot(parser, "robot profile TOML to compare with and start a fit from")
    parser.add_argument("--fit", metavar="NAME[,NAME...]", help="robot-profile coefficients to fit, by their "
                        "file names, e.g. body.drag_coefficient,fin.crossflow_drag_coefficient")
    parser.add_argument("--out", type=path, metavar="FILE.toml", help="write the fitted robot profile (needs --fit)")
    parser.add_argument("--plot", type=path, metavar="FILE.png", help="draw measured against simulated speed, error bars, y = x")
    add_force(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object (SI units) instead of tables")


def run(args) -> int:
    from fin_designer.validate.run import validate_file

    command = invoked_command(NAME)  # recorded in what the command writes
    res = validate_file(args.trials, solutions=args.solutions, robot=args.robot, fit=args.fit, out=args.out,
                        plot=args.plot, command=command, force=args.force)
    if args.json:
        print_json(res.as_dict())
        return 0
    tr = res.trials
    if tr.solutions is not None:  # first line: whose fins the names are
        print(tr.solutions.banner())
    if tr.synthetic:
        print(f"SYNTHETIC trials: {tr.path} is marked SYNTHETIC (not measurements)\n")
    print(f"Table II: {tr.path} ({tr.kind}, {len(tr.fins)} fins) against the model on {res.base.robot.name} "
          f"(speed over the last {tr.window_s:g} s of {tr.duration_s:g} s from rest)")
    print(_table_ii(res.base))
    if res.fit is not None:
        print()
        print(_fit(res))
    for path in (res.profile_written, res.plot_written):
        if path is not None:
            print(f"wrote {path}")
    return 0


def _table_ii(comp) -> str:
    """Table II of a comparison, then its summary (:func:`_summary`)."""
    power = any(r.n_power for r in comp.rows)
    rows = [{"fin": r.name, "sim": _shown(r.simulated_m_s), "meas": r.measured_mean_m_s * 100,
             "sd": _shown(r.measured_sd_m_s), "n": r.n_trials, "diff": _shown(r.difference_m_s),
             "ratio": _shown(r.ratio, 1.0),
             "psim": _shown(r.simulated_power_W, 1e3), "pmeas": _shown(r.measured_power_W, 1e3)} for r in comp.rows]
    cols = [("fin", "fin", "s"), ("sim", "simulated_cm_s", ".2f"), ("meas", "measured_cm_s", ".2f"),
            ("sd", "sd_cm_s", ".2f"), ("n", "trials", "d"), ("diff", "sim-meas_cm_s", "+.2f"),
            ("ratio", "sim/meas", ".2f")]
    if power:
        cols += [("psim", "sim_power_mW", ".3f"), ("pmeas", "meas_power_mW", ".3f")]
    return table(rows, cols) + "\n" + _summary(comp)


def _shown(v, factor: float = 100.0):
    """``v`` in display units (default m/s to cm/s); None, shown as -, when it is not finite."""
    return v * factor if math.isfinite(v) else None


def _summary(comp) -> str:
    invalid = [r.name for r in comp.rows if not math.isfinite(r.simulated_m_s)]
    lines = []
    if invalid:
        lines.append(f"the model calls {', '.join(invalid)} invalid (left out of the summary)")
    if not math.isfinite(comp.mae_m_s):
        return "\n".join(lines + ["no fin the model can swim: no summary"])
    rel = f" ({comp.relative_mae * 100:.0f} % of measured)" if math.isfinite(comp.relative_mae) else ""
    side = "over-predicts" if comp.bias_m_s > 0 else "under-predicts"
    lines.append(f"mean absolute error {comp.mae_m_s * 100:.2f} cm/s{rel}; bias {comp.bias_m_s * 100:+.2f} cm/s "
                 f"(the model {side})")
    if comp.rank_agrees is None:
        lines.append("ranking: needs two fins or more")
    else:
        rho = f"Spearman {comp.spearman:.2f}" if math.isfinite(comp.spearman) else "Spearman undefined (ties)"
        lines.append(f"ranking {'agrees' if comp.rank_agrees else 'DIFFERS'} ({rho}): measured "
                     f"{' > '.join(comp.measured_order)}; simulated {' > '.join(comp.simulated_order)}")
    return "\n".join(lines)


def _fit(res) -> str:
    f = res.fit
    what = "speed and power" if f.used_power else "speed"
    out = [f"fit of {len(f.coefficients)} coefficient(s) to {len(f.fins)} fins ({what}; {f.n_swims} swims, "
           f"bounded least squares):"]
    cols = [("name", "coefficient", "s"), ("start", "start", ".4g"), ("value", "fitted", ".4g"),
            ("se", "std_error", ".2g"), ("rel", "rel_se_%", ".1f")]
    if any(c.at_bound for c in f.coefficients):
        cols.append(("note", "", "s"))
    out.append(table([{"name": c.name, "start": c.start, "value": c.value, "se": c.se,
                       "rel": c.se / c.value * 100 if c.value else math.nan,
                       "note": "AT BOUND (a factor 1000 from the start)" if c.at_bound else ""}
                      for c in f.coefficients], cols))
    if len(f.coefficients) > 1:
        out.append("correlations: " + "; ".join(
            f"{a.name} ~ {b.name} {f.correlation[i, j]:+.2f}"
            for i, a in enumerate(f.coefficients) for j, b in enumerate(f.coefficients) if j > i))
    widened = f" (standard errors widened x{math.sqrt(f.scale):.2f}: the fit is worse than the trial scatter)" \
        if f.scale > 1 else ""
    out.append(f"chi2 {f.chi2:.3g} for {f.dof} degrees of freedom{widened}; Jacobian condition {f.condition:.3g}")
    if f.pooled_sd:
        out.append("some fins have one trial: their standard error uses the pooled trial scatter")
    out.append(f"\non the fitted profile {f.robot.name}:")
    out.append(_table_ii(res.fitted))
    out.append("\nleave-one-fin-out (each fin predicted by a fit to the others):")
    cols = [("fin", "fin", "s"), ("pred", "predicted_cm_s", ".2f"), ("meas", "measured_cm_s", ".2f"),
            ("err", "error_cm_s", "+.2f")]
    if any(x.problem for x in f.lofo):
        cols.append(("note", "not predicted because", "s"))
    out.append(table([{"fin": x.name, "pred": _shown(x.predicted_m_s), "meas": x.measured_m_s * 100,
                       "err": _shown(x.error_m_s), "note": x.problem or ""} for x in f.lofo], cols))
    if math.isfinite(f.lofo_rms_m_s):
        out.append(f"leave-one-fin-out rms error {f.lofo_rms_m_s * 100:.2f} cm/s")
    if res.trials.synthetic:
        out.append("(SYNTHETIC trials: this fit describes no real robot)")
    return "\n".join(out)
