"""Tank trials against the model (`fin-designer validate`): read, compare, fit (docs/validation.md).

Public API::

    read_trials(path, solutions=None) -> Trials          # speeds or video tracks, SI
    compare(trials, robot) -> Comparison                  # Table II and its summary
    fit_profile(trials, robot, parse_names(robot, "body.drag_coefficient")) -> FitResult
    run.validate_file(path, fit=..., out=...) -> Validation  # the command: these, and the fitted profile TOML
"""

from fin_designer.validate.compare import Comparison, FinComparison, compare
from fin_designer.validate.fit import FitError, FitResult, fit_profile
from fin_designer.profile_keys import continuous_names, parse_names
from fin_designer.validate.trials import FinTrials, Trials, read_trials

__all__ = ["read_trials", "Trials", "FinTrials", "compare", "Comparison", "FinComparison", "fit_profile",
           "FitResult", "FitError", "parse_names", "continuous_names"]
