"""`fin-designer validate` as one library call: read trials, compare, fit, write (atomically, last)."""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.errors import InputError
from fin_designer.fileio import atomic_write_bytes, atomic_write_text, toml_text
from fin_designer.robot import RobotProfile, load_robot, robot_to_toml_dict
from fin_designer.validate.compare import Comparison, compare
from fin_designer.validate.fit import FitResult, fit_profile
from fin_designer.profile_keys import parse_names
from fin_designer.validate.trials import Trials, read_trials


@dataclass(frozen=True)
class Validation:
    trials: Trials
    base: Comparison                 # on the given (or shipped) profile
    fit: FitResult | None = None
    fitted: Comparison | None = None  # on the fitted profile
    profile_written: Path | None = None
    plot_written: Path | None = None

    def as_dict(self) -> dict:
        sols = self.trials.solutions
        out = {"solutions": None if sols is None else str(sols.path),
               "solutions_why": None if sols is None else sols.why,
               "synthetic": self.trials.synthetic, "trials": self.base.as_dict()}
        if self.fit is not None:
            out["fit"] = self.fit.as_dict() | {"robot": self.fit.robot.as_dict()}
            out["fitted"] = self.fitted.as_dict()
        out["profile_written"] = None if self.profile_written is None else str(self.profile_written)
        out["plot_written"] = None if self.plot_written is None else str(self.plot_written)
        return out


def validate_file(trials_path, *, solutions=None, robot=None, fit: str | None = None, out=None,
                  plot=None, command: str = "", force: bool = False) -> Validation:
    """Read ``trials_path``, compare it with the model on ``robot`` (a path, a RobotProfile or
    None for the shipped one), optionally fit ``fit`` ("table.key,..."), and write the fitted
    profile to ``out`` and the plot to ``plot``. Files are written only after everything succeeded,
    and only where :class:`fin_designer.ownership.Outputs` allows (never over an input; over a file
    fin-designer did not write only with ``force``)."""
    if out is not None and fit is None:
        raise InputError("--out writes a fitted profile; add --fit NAME[,NAME...] (e.g. --fit body.drag_coefficient)")
    if plot is not None and not str(plot).lower().endswith(".png"):
        raise InputError(f"--plot {plot}: the plot file must end in .png")
    if out is not None and not str(out).lower().endswith(".toml"):
        raise InputError(f"--out {out}: the fitted profile is TOML; name it *.toml")
    base_path = Path(robot) if isinstance(robot, (str, Path)) else paths.default_robot_path()
    from fin_designer.ownership import Outputs
    from fin_designer.robot import FITTED_ROBOT
    from fin_designer.validate.plot import VALIDATION_PLOT, plot_bytes

    outputs = Outputs((trials_path, solutions, base_path), force)
    if out is not None:
        outputs.file(out, FITTED_ROBOT)
    if plot is not None:
        outputs.file(plot, VALIDATION_PLOT, "--plot")
    profile = robot if isinstance(robot, RobotProfile) else load_robot(robot)
    sols = None
    if solutions is not None:
        from fin_designer.optimize.solutions import load_solutions

        sols = load_solutions(solutions)
    trials = read_trials(trials_path, sols)
    coefs = parse_names(profile, fit) if fit is not None else None
    base = compare(trials, profile)
    result = fit_profile(trials, profile, coefs) if coefs is not None else None
    fitted = compare(trials, result.robot) if result is not None else None
    png = plot_bytes(base, fitted) if plot is not None else None
    text = fitted_profile_text(result, trials, base_path, command, Path(out).resolve().parent) if out is not None else None
    written_profile = None if text is None else atomic_write_text(out, text)  # an OSError is one ExportError
    written_plot = None if png is None else atomic_write_bytes(plot, png)
    return Validation(trials, base, result, fitted, written_profile, written_plot)


def _portable_command(command: str, out_dir: Path) -> str:
    """The command line with every absolute path in it named as :func:`paths.relative_name` does."""
    import shlex

    try:
        words = shlex.split(command)
    except ValueError:
        return command
    return " ".join(shlex.quote(paths.relative_name(w, out_dir) if Path(w).is_absolute() else w) for w in words)


def fitted_profile_text(fit: FitResult, trials: Trials, base_path: Path, command: str, out_dir: Path) -> str:
    """The fitted robot profile TOML: the schema of profiles/robot-14cm.toml plus [provenance].
    Files are named relative to the project root when inside it, else to ``out_dir`` (the
    profile's folder): no local absolute path."""
    trials_name = paths.relative_name(trials.path, out_dir)
    base_name = paths.relative_name(base_path, out_dir)
    command = _portable_command(command, out_dir) if command else command
    data = robot_to_toml_dict(fit.robot)
    data["name"] = fit.robot.name
    data["description"] = (f"{fit.robot.name}: {', '.join(c.name for c in fit.coefficients)} fitted to tank trials "
                           f"{trials.path.name}" + (" (SYNTHETIC trials)" if trials.synthetic else ""))
    data["provenance"] = {
        "fitted_by": command or "fin-designer validate --fit",
        "date_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        "trials_file": trials_name,
        "trials_sha256": trials.sha256,
        "trials_synthetic": trials.synthetic,
        "base_profile": base_name,
        "chi2": fit.chi2,
        "dof": fit.dof,
        "covariance_scale": fit.scale,
        "used_power": fit.used_power,
        "leave_one_out_rms_m_s": fit.lofo_rms_m_s,
        "coefficients": {c.name: {"start": c.start, "value": c.value, "se": c.se, "at_bound": c.at_bound}
                         for c in fit.coefficients},
        "correlation": fit.correlation.tolist(),
        "residuals": {name: ({"speed_m_s": float(v)} | ({"power_W": float(p)} if np.isfinite(p) else {}))
                      for name, v, p in zip(fit.fins, fit.speed_residuals_m_s, fit.power_residuals_W)},
    }
    header = [
        "fin-designer robot profile fitted by `fin-designer validate --fit` (SI units, same schema as",
        "profiles/robot-14cm.toml; pass it to `fin-designer optimize --robot FILE` or `simulate --robot FILE`).",
        f"Sources: the fitted coefficients ({', '.join(c.name for c in fit.coefficients)}) come from this fit to",
        f"{trials_name} (sha256 in [provenance]); every other number is copied unchanged from",
        f"{base_name}, whose comments give their sources.",
    ]
    if trials.synthetic:
        header.append("SYNTHETIC: the trials were synthetic, not measurements; this profile describes no real robot.")
    return toml_text(data, "\n".join(header))
