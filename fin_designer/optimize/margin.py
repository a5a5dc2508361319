"""The study's margin from the fold cliff: a graded constraint on the largest joint angle reached.

Why: NSGA-II pushes the front to the edge of the model's validity, because the fastest designs
are there. Past that edge a joint folds beyond 90 deg (the simulator calls the design invalid),
and the edge is a cliff, not a slope: the shipped Fin1 of the first paper-scale study reached
0.65 rad and 44 % of its neighbours 0.1 % away folded (issue 18). A constraint on validity alone
keeps such designs on the front.

The margin: ``max_joint_angle_rad / DEFAULT_JOINT_MARGIN_RAD - 1 <= 0`` (dimensionless like every
other constraint of the problem, 0 at the margin, graded so pymoo can climb back). Measured with
``python scripts/fold_margin.py`` (docs/study.md, "Margin from the fold cliff"): 2996 valid
designs around the four shipped fins (8 % normal perturbations of every gene), each with eight
neighbours 0.1 % away. No design whose largest joint angle stayed below 0.50 rad had a folding
neighbour; from 0.50 rad up they did (10 % of the designs at 0.50-0.55 rad, and the shipped Fin1
at 0.65 rad). A folding design passes pi/2 = 1.571 rad. The margin is 0.45 rad, 0.05 rad (10 %)
below the smallest angle with a folding neighbour, so the 0.1 % neighbours of every design that
meets it swim.

A study made before the margin has none (its stored problem says so) and resumes as it was;
``optimize --joint-margin 0`` turns it off.
"""

from __future__ import annotations

DEFAULT_JOINT_MARGIN_RAD = 0.45
