"""`fin-designer plan`: the next tank trials (which fins, which gaits, which new prints) that pin the model."""

from __future__ import annotations

import math

from fin_designer.cli._common import add_force, add_robot, count, invoked_command, number, path, print_json, table, whole

NAME = "plan"
ORDER = 76
HELP = "plan the next tank trials: which fins to swim at which gaits, which to print (D-optimal or ship-fin variance)"
DESCRIPTION = (
    "Propose the trials that best pin the robot coefficients --fit names, from the same sensitivities "
    "`validate --fit` uses: the printed fins (--solutions, --trials) at their design gaits and at gaits within the "
    "servo's range, and new prints (--candidates: a front.csv or a solutions file), within --prints K new fins and "
    "--swims N trials. Noise per trial: speed sd 3 %, power sd 5 % (--speed-sd, --power-sd). Greedy sequential "
    "design on log det of the information (d-optimal) or on the variance of the --ship fins' predicted speed and "
    "efficiency (speed-variance). Writes a trials CSV (--out) to fill in and read with `validate`, and prints the "
    "expected standard error of every coefficient after the plan against today's. docs/validation.md."
)


def add_arguments(parser):
    parser.add_argument("--fit", metavar="NAME[,NAME...]", required=True,
                        help="robot-profile coefficients to pin, as `validate --fit` names them, e.g. "
                             "body.drag_coefficient,fin.crossflow_drag_coefficient")
    add_robot(parser, "robot profile TOML; its [fit] covariance is today's knowledge")
    parser.add_argument("--solutions", type=path, metavar="FILE", help="solutions file of the fins already printed")
    parser.add_argument("--trials", type=path, metavar="FILE", help="trials file of the fins already swum (its measured trials "
                        "count as information in hand)")
    parser.add_argument("--candidates", type=path, metavar="FILE", help="candidates for new prints: a study's front.csv or a "
                        "solutions file")
    parser.add_argument("--prints", type=whole(1000), default=0, metavar="K", help="new fins you can print (default 0)")
    parser.add_argument("--swims", type=whole(10000), default=12, metavar="N", help="trials in all (default 12)")
    parser.add_argument("--gaits", default="4x4", metavar="NAxNF", help="grid of amplitudes x frequencies over the "
                        "genome's box, kept where the servo can drive it (default 4x4)")
    parser.add_argument("--criterion", default="d-optimal", choices=("d-optimal", "speed-variance"),
                        help="d-optimal: log det of the information; speed-variance: the --ship fins' predicted "
                             "speed and efficiency variance")
    parser.add_argument("--ship", metavar="NAME[,NAME...]", help="the fins you mean to ship (speed-variance)")
    parser.add_argument("--speed-sd", type=number("positive", at_most=1.0), default=0.03, metavar="RATIO",
                        help="relative sd of one trial's speed, dimensionless (default 0.03)")
    parser.add_argument("--power-sd", type=number("positive", at_most=1.0), default=0.05, metavar="RATIO",
                        help="relative sd of one trial's power, dimensionless (default 0.05)")
    parser.add_argument("--no-power", action="store_true", help="plan for speeds only (no power measurement)")
    parser.add_argument("--prior-sd", type=number("positive", at_most=10.0), default=0.5, metavar="RATIO",
                        help="default prior sd of ln c, dimensionless, for a coefficient without a [fit] covariance "
                             "(default 0.5)")
    parser.add_argument("--max-candidates", type=count(10000), default=24, metavar="M",
                        help="candidates considered, spread along the front by speed (default 24)")
    parser.add_argument("--out", type=path, metavar="FILE.csv", help="write the trials file to fill in")
    add_force(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object (SI units)")


def run(args) -> int:
    from fin_designer.validate.plan import plan_trials

    command = invoked_command(NAME)  # recorded in what the command writes
    p = plan_trials(fit=args.fit, robot=args.robot, solutions=args.solutions, trials=args.trials,
                    candidates=args.candidates, prints=args.prints, swims=args.swims, gaits=args.gaits,
                    criterion=args.criterion, ship=args.ship, speed_sd=args.speed_sd, power_sd=args.power_sd,
                    prior_sd=args.prior_sd, with_power=not args.no_power, max_candidates=args.max_candidates,
                    out=args.out, force=args.force, command=command)
    if args.json:
        print_json(p.as_dict())
        return 0
    print(f"plan: {len(p.trials)} trials ({p.criterion}; greedy sequential design over {p.conditions} fin-gait "
          f"conditions, {p.gaits} grid gaits; noise per trial: speed sd {p.speed_sd:.0%}"
          + (f", power sd {p.power_sd:.0%}" if p.with_power else ", no power") + ")")
    print(f"today's information: {p.prior}")
    print(table([{"fin": t.fin, "trial": t.trial, "a": t.amplitude_rad, "f": t.frequency_Hz,
                  "gait": "design" if t.design_gait else "other", "new": "NEW PRINT" if t.new_print else ""}
                 for t in p.trials],
                [("fin", "fin", "s"), ("trial", "trial", "d"), ("a", "amplitude_rad", ".3f"),
                 ("f", "frequency_Hz", ".2f"), ("gait", "gait", "s"), ("new", "", "s")]))
    print("\nexpected standard errors (validate --fit of today's trials and the plan's):")
    print(table([{"name": c.name, "value": c.value, "today": c.se_today, "src": c.today, "after": c.se_after,
                  "only": c.se_plan_only if math.isfinite(c.se_plan_only) else None,
                  "red": c.reduction * 100, "note": "" if c.pinned else "NOT PINNED"} for c in p.coefficients],
                [("name", "coefficient", "s"), ("value", "value", ".4g"), ("today", "se_today", ".2g"),
                 ("src", "today_from", "s"), ("after", "se_after", ".2g"), ("only", "se_plan_alone", ".2g"),
                 ("red", "reduction_%", ".0f"), ("note", "", "s")]))
    for c in p.coefficients:
        if not c.pinned:
            print(f"{c.name} is not pinned by any affordable plan: {c.reason}")
    for s, (v0, v1, e0, e1) in p.ship_rel_sd.items():
        print(f"{s}: predicted speed sd {v0:.1%} -> {v1:.1%}, efficiency sd {e0:.1%} -> {e1:.1%}")
    if p.prints:
        print(f"\nprint {', '.join(p.prints)}:")
        for cmd in p.export_commands:
            print(f"  {cmd}")
    for note in p.notes:
        print(note)
    if p.written is not None:
        print(f"wrote {p.written}")
    return 0
