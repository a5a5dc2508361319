"""The study's margin from the fold cliff: a graded constraint on the largest joint angle reached.

Why: NSGA-II pushes the front to the edge of the model's validity, and that edge is a cliff (past
it a joint folds beyond 90 deg), so a constraint on validity alone keeps designs on the front
whose 0.1 % neighbours fold (issue 18). The constraint ``max_joint_angle_rad /
DEFAULT_JOINT_MARGIN_RAD - 1 <= 0`` (:func:`fin_designer.optimize.problem.objectives_and_constraints`)
keeps 0.05 rad below the smallest angle at which ``python scripts/fold_margin.py`` found a folding
neighbour (0.50 rad); the measurement and its table are in docs/study.md, "Margin from the fold
cliff". A study made before the margin has none and resumes as it was; ``optimize --joint-margin
0`` turns it off.
"""

from __future__ import annotations

DEFAULT_JOINT_MARGIN_RAD = 0.45
