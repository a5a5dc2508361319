"""Robustness of a design: does its predicted performance survive the tolerances of the real part?

A printed, driven fin differs from its genes. Each tolerance is data in the file that owns it
(the table of what varies, how it is sampled and from which key: docs/robustness.md,
"Tolerances"): the servo's resolutions and the water's density range (robot profile), the plane
and layer accuracy (printer), the prediction error of E and zeta (calibration) and the fitted
coefficients' covariance (a fitted robot's ``[fit]``). Where no tolerance is given the gene gets a
normal relative sd of :data:`FALLBACK_RELATIVE_SD` (1 %), and :attr:`Tolerances.sources` says so.

Samples are deterministic: :func:`draw` takes ``n`` and a seed and returns the same standard
draws whatever designs they are applied to, so a design's robustness never depends on which
other designs are evaluated with it (and two designs are compared at common random numbers).
Sample k of a batch shares one robot, so m designs at n samples are one call of
:func:`fin_designer.simulate.swim_batch` with n x m rows on a table of n robots
(:class:`fin_designer.robot.RobotRows`), bitwise what a call per sample gives.

Statistics (:class:`Robustness`): the fraction of samples the model calls invalid, the fraction
of valid samples over the robot's power limit, and the median and 10th percentile of speed,
efficiency and power. An invalid sample does not swim: it counts as speed 0 and efficiency 0 in
their percentiles, and is left out of the power's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from fin_designer import paths
from fin_designer.design import N_GENES, check_genes, gene_index
from fin_designer.genome import DAMPING, HEIGHT, MODULUS, Layout
from fin_designer.errors import InputError

FALLBACK_RELATIVE_SD = 0.01  #: relative sd of a gene with no stated tolerance (issue 18's 1 %)
DEFAULT_SAMPLES = 100
DEFAULT_SEED = 18
MAX_SAMPLES = 100_000
_A, _F, _L = (gene_index(n) for n in ("amplitude_rad", "frequency_Hz", "length_m"))
_N_UNIFORM = 5  # amplitude, frequency, length, height, water density
_N_NORMAL = 3   # modulus, damping, thickness (the fitted coefficients follow)


@dataclass(frozen=True)
class Tolerances:
    """Every tolerance of one robot, printer and calibration (SI; module docstring).

    amplitude_resolution_rad, frequency_resolution_Hz : servo resolutions (uniform +-half).
    plane_accuracy_m : L and d (uniform +-this), or ``None``: 1 % normal.
    thickness_sd_m : sd of the laminate thickness, or ``None``: 1 % normal.
    water_density_range_kg_m3 : (low, high), uniform.
    modulus_sd_table : ((E_Pa, sd_E / E), ...) at the calibration's specimens' cores, increasing E
        (linear in E between them, the end value outside), or empty: 1 % normal.
    damping_sd_table : ((E_Pa, sd_zeta), ...) likewise, or empty: 1 % of zeta.
    fit_fields, fit_covariance : RobotProfile fields and their covariance (SI^2), or empty.
    sources : what -> where the tolerance came from (shown by ``simulate --robustness``).
    """

    amplitude_resolution_rad: float
    frequency_resolution_Hz: float
    plane_accuracy_m: float | None
    thickness_sd_m: float | None
    water_density_range_kg_m3: tuple[float, float]
    modulus_sd_table: tuple[tuple[float, float], ...] = ()
    damping_sd_table: tuple[tuple[float, float], ...] = ()
    fit_fields: tuple[str, ...] = ()
    fit_covariance: tuple[tuple[float, ...], ...] = ()
    sources: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        for name in ("water_density_range_kg_m3", "modulus_sd_table", "damping_sd_table", "fit_fields",
                     "fit_covariance"):
            value = getattr(self, name)
            object.__setattr__(self, name, tuple(tuple(v) if isinstance(v, (list, tuple)) else v for v in value))

    def modulus_relative_sd(self, E_Pa: np.ndarray) -> np.ndarray:
        """sd(E)/E of each modulus: the calibration's at the core giving it, else 1 %."""
        E = np.asarray(E_Pa, float)
        if not self.modulus_sd_table:
            return np.full(E.shape, FALLBACK_RELATIVE_SD)
        t = np.asarray(self.modulus_sd_table)
        return np.interp(E, t[:, 0], t[:, 1])

    def damping_sd(self, E_Pa: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """sd(zeta) of each design: the calibration's at its core, else 1 % of zeta."""
        zeta = np.asarray(zeta, float)
        if not self.damping_sd_table:
            return FALLBACK_RELATIVE_SD * zeta
        t = np.asarray(self.damping_sd_table)
        return np.interp(np.asarray(E_Pa, float), t[:, 0], t[:, 1])

    def as_dict(self) -> dict:
        """Plain numbers and lists (JSON), so a study can record the tolerances it optimised under."""
        def lists(v):
            return [lists(x) for x in v] if isinstance(v, tuple) else v

        return {k: lists(getattr(self, k)) for k in self.__dataclass_fields__ if k != "sources"}

    @classmethod
    def from_dict(cls, d: dict) -> Tolerances:
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k != "sources"})


def tolerances_for(robot, printer=None, calibration=None) -> Tolerances:
    """The tolerances of ``robot`` (RobotProfile), ``printer`` (a Printer, a name, or ``None`` for
    the calibration's printer, else :data:`fin_designer.paths.DEFAULT_PRINTER`) and ``calibration``
    (a Calibration or ``None``)."""
    from fin_designer.materials import Printer, load_printer

    if not isinstance(printer, Printer):
        printer = load_printer(printer or (calibration.printer if calibration is not None and calibration.printer
                                           else paths.DEFAULT_PRINTER))
    sources = {what: f"robot {robot.name} {key}" for what, key in (
        ("amplitude", "[servo] amplitude_resolution_rad"), ("frequency", "[servo] frequency_resolution_Hz"),
        ("water density", "[water] density_min/max_kg_m3"))}
    plane = printer.plane_accuracy_m
    sources["length, height"] = (f"printer {printer.name} plane_accuracy_m" if plane is not None
                                 else f"none given (printer {printer.name}): 1 % sd")
    thickness = None
    if printer.layer_accuracy_m is not None:
        layers = max(round(robot.fin_thickness_m / printer.layer_pitch_m), 1)
        thickness = printer.layer_accuracy_m * math.sqrt(layers)
        sources["thickness"] = f"printer {printer.name} layer_accuracy_m x sqrt({layers} layers)"
    else:
        sources["thickness"] = f"none given (printer {printer.name}): 1 % sd"
    pe = calibration.prediction_error if calibration is not None else None
    where = calibration.source_path if calibration is not None else ""
    e_table, z_table = (), ()
    if pe is not None:
        e_table = _table(calibration, pe.modulus_t_inner_m, pe.modulus_relative_sd)
        if pe.has_damping:
            z_table = _table(calibration, pe.damping_t_inner_m, pe.damping_sd)
    sources["modulus"] = (f"calibration [prediction_error] ({where})" if e_table
                          else "no calibration prediction error: 1 % sd")
    sources["damping"] = (f"calibration [prediction_error] ({where})" if z_table
                          else "no damping prediction error: 1 % sd")
    fit_fields = ()
    if robot.fit_coefficients:
        from fin_designer.profile_keys import field_of

        fit_fields = tuple(field_of(robot, name) for name in robot.fit_coefficients)
        sources["fitted coefficients"] = f"robot {robot.name} [fit] covariance ({', '.join(robot.fit_coefficients)})"
    return Tolerances(robot.servo_amplitude_resolution_rad, robot.servo_frequency_resolution_Hz, plane, thickness,
                      (robot.water_density_min_kg_m3, robot.water_density_max_kg_m3), e_table, z_table, fit_fields,
                      robot.fit_covariance, sources)


def _table(calibration, t_inner_m, values) -> tuple[tuple[float, float], ...]:
    """(E at each core inside the calibrated range, value) pairs, increasing E."""
    lo, hi = calibration.t_inner_min_m, calibration.t_inner_max_m
    rows = [(float(calibration.modulus_at(min(max(t, lo), hi))), float(v)) for t, v in zip(t_inner_m, values)]
    return tuple(sorted(rows))


@dataclass(frozen=True)
class Draws:
    """Standard draws of n samples: uniform (n, 5) in [0, 1) and normal (n, 3 + n_fit)."""

    uniform: np.ndarray
    normal: np.ndarray
    seed: int

    def __len__(self) -> int:
        return len(self.uniform)


def draw(n: int, seed: int | tuple = DEFAULT_SEED, n_fit: int = 0) -> Draws:
    """``n`` samples of standard draws from ``seed`` (an int or a tuple of ints, e.g. (seed,
    replicate, generation)); the same whatever designs they are applied to."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_SAMPLES:
        raise InputError(f"robustness samples {n!r} is not a whole number 1-{MAX_SAMPLES}; give e.g. 32")
    rng = np.random.default_rng(list(np.atleast_1d(seed)) if not isinstance(seed, int) else seed)
    uniform = rng.random((int(n), _N_UNIFORM))
    normal = rng.standard_normal((int(n), _N_NORMAL + n_fit))
    return Draws(uniform, normal, seed if isinstance(seed, int) else int(np.atleast_1d(seed)[0]))


def perturbed(genes, robot, tol: Tolerances, draws: Draws):
    """Yield (genes_k (m, 6), robot_k) for every sample k: the designs and the robot as printed and driven.

    A graded fin's segments (genes (m, 6 + 2 (N - 1))) each get their own core's sd, from one
    common draw: the calibration's error is systematic (one material batch, one curve), so every
    step of one print errs the same way; a planform's segment heights all move by the one draw of
    the outline's plane accuracy (its root's as a rectangle's height); the draw layout stays that
    of a uniform fin."""
    g = check_genes(genes, robot.n_segments)
    layout = Layout.of_row(g.shape[1], robot.n_segments)
    e_cols, z_cols = layout.family_columns(MODULUS), layout.family_columns(DAMPING)
    d_cols = layout.family_columns(HEIGHT)  # a planform's every segment height, by the one draw of the outline
    E, zeta = g[:, e_cols], g[:, z_cols]  # every stored segment's core (one column for six genes)
    sd_E = tol.modulus_relative_sd(E.reshape(-1)).reshape(E.shape) * E
    sd_z = tol.damping_sd(E.reshape(-1), zeta.reshape(-1)).reshape(zeta.shape)
    chol = None
    if tol.fit_fields:
        cov = np.asarray(tol.fit_covariance, float)
        w, v = np.linalg.eigh(cov)
        chol = v * np.sqrt(np.clip(w, 0, None))  # cov = chol chol^T, also when only semi-definite
    for k in range(len(draws)):
        u, z = draws.uniform[k], draws.normal[k]
        out = g.copy()
        out[:, _A] += (u[0] - 0.5) * tol.amplitude_resolution_rad
        out[:, _F] += (u[1] - 0.5) * tol.frequency_resolution_Hz
        for cols, uu in (([_L], u[2]), (d_cols, u[3])):
            if tol.plane_accuracy_m is not None:
                out[:, cols] += (2 * uu - 1) * tol.plane_accuracy_m
            else:  # the normal draw of the uniform's quantile: no extra draw, so the layout stays fixed
                out[:, cols] *= 1 + FALLBACK_RELATIVE_SD * _quantile(uu)
        out[:, e_cols] = np.maximum(E + sd_E * z[0], 1e-3 * E)
        out[:, z_cols] = np.maximum(zeta + sd_z * z[1], 0.0)
        lo, hi = tol.water_density_range_kg_m3
        h_sd = tol.thickness_sd_m if tol.thickness_sd_m is not None else FALLBACK_RELATIVE_SD * robot.fin_thickness_m
        changes = {"water_density_kg_m3": lo + u[4] * (hi - lo),
                   "fin_thickness_m": max(robot.fin_thickness_m + h_sd * z[2], 0.5 * robot.fin_thickness_m)}
        if chol is not None:
            delta = chol @ z[_N_NORMAL:_N_NORMAL + len(tol.fit_fields)]
            for name, d in zip(tol.fit_fields, delta):
                base = getattr(robot, name)
                changes[name] = max(base + float(d), 0.0 if base == 0 else 1e-3 * base)
        yield out, robot.varied(**changes)


def _quantile(u: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(min(max(u, 1e-12), 1 - 1e-12)))


@dataclass(frozen=True)
class Robustness:
    """The statistics of one design over its samples (SI; module docstring). ``nan`` power
    statistics mean no sample was valid."""

    samples: int
    seed: int
    invalid_fraction: float
    over_power_fraction: float
    speed_m_s_median: float
    speed_m_s_p10: float
    efficiency_median: float
    efficiency_p10: float
    power_W_median: float
    power_W_p10: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def as_toml_dict(self) -> dict:
        """As :meth:`as_dict` without NaN (TOML has it, but readers of the solutions file need not)."""
        return {k: v for k, v in self.as_dict().items() if not (isinstance(v, float) and math.isnan(v))}


#: keys of the ``[solutions.robustness]`` table, in order (SI; see :class:`Robustness`)
KEYS = tuple(Robustness.__dataclass_fields__)


@dataclass(frozen=True)
class SampleResults:
    """Raw results (n_samples, m designs): speed, efficiency, power and validity of every sample."""

    speed_m_s: np.ndarray
    efficiency: np.ndarray
    power_W: np.ndarray
    valid: np.ndarray
    max_joint_angle_rad: np.ndarray

    def statistics(self, max_power_W: float | None, seed: int) -> list[Robustness]:
        n = self.speed_m_s.shape[0]
        speed = np.where(self.valid, self.speed_m_s, 0.0)
        eff = np.where(self.valid, self.efficiency, 0.0)
        power = np.where(self.valid, self.power_W, np.nan)
        over = self.valid & (self.power_W > max_power_W) if max_power_W is not None else np.zeros_like(self.valid)
        out = []
        for j in range(speed.shape[1]):
            p = power[:, j][np.isfinite(power[:, j])]
            out.append(Robustness(
                samples=n, seed=seed, invalid_fraction=float(np.mean(~self.valid[:, j])),
                over_power_fraction=float(np.mean(over[:, j])),
                speed_m_s_median=float(np.median(speed[:, j])), speed_m_s_p10=float(np.percentile(speed[:, j], 10)),
                efficiency_median=float(np.median(eff[:, j])), efficiency_p10=float(np.percentile(eff[:, j], 10)),
                power_W_median=float(np.median(p)) if p.size else math.nan,
                power_W_p10=float(np.percentile(p, 10)) if p.size else math.nan))
        return out


def sample_batch(genes, robot=None, *, tolerances: Tolerances | None = None, draws: Draws | None = None,
                 samples: int = DEFAULT_SAMPLES, seed=DEFAULT_SEED, settings=None, calibration=None,
                 printer=None, evaluate=None) -> SampleResults:
    """Swim every design of ``genes`` (m, 6) at every sample: one ``swim_batch`` call of n x m rows,
    each sample's rows on its own robot (or ``evaluate(genes, robot)``, a study's evaluator:
    valid where its violation is 0; one call per sample unless it takes a RobotRows)."""
    from fin_designer.evaluation import evaluate_with
    from fin_designer.robot import RobotRows, load_robot
    from fin_designer.simulate import swim_batch

    robot = load_robot() if robot is None else robot
    tol = tolerances if tolerances is not None else tolerances_for(robot, printer, calibration)
    draws = draws if draws is not None else draw(samples, seed, len(tol.fit_fields))
    keys = SampleResults.__dataclass_fields__
    per_sample = list(perturbed(genes, robot, tol, draws))
    n, m = len(per_sample), len(per_sample[0][0])
    stacked = np.concatenate([g for g, _ in per_sample])  # row k m + j: design j at sample k
    rows = RobotRows.stacked([r for _, r in per_sample], m)
    got = swim_batch(stacked, rows, settings) if evaluate is None else evaluate_with(evaluate, rows, stacked)
    return SampleResults(**{k: np.asarray(getattr(got, k)).reshape(n, m) for k in keys})


def robustness_batch(genes, robot=None, *, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED,
                     calibration=None, printer=None, settings=None, evaluate=None) -> list[Robustness]:
    """The :class:`Robustness` of each design of ``genes`` (m, 6), SI, at ``samples`` samples of
    the tolerances of ``robot``, ``printer`` and ``calibration`` (module docstring)."""
    from fin_designer.robot import load_robot

    robot = load_robot() if robot is None else robot
    res = sample_batch(genes, robot, samples=samples, seed=seed, calibration=calibration, printer=printer,
                       settings=settings, evaluate=evaluate)
    return res.statistics(robot.max_power_W, seed)


def robustness(design, robot=None, **kw) -> Robustness:
    """The :class:`Robustness` of one :class:`~fin_designer.design.FinDesign` (see :func:`robustness_batch`)."""
    return robustness_batch(design.to_genes()[None, :], robot, **kw)[0]


@dataclass(frozen=True)
class RobustRule:
    """What ``select`` calls a robust fin: at most ``max_invalid_fraction`` of its samples invalid
    (default none) and a 10th percentile speed at least (1 - ``max_speed_drop``) of its nominal
    prediction (default within 5 %)."""

    max_invalid_fraction: float = 0.0
    max_speed_drop: float = 0.05

    def __post_init__(self):
        if not 0 <= self.max_invalid_fraction < 1 or not 0 <= self.max_speed_drop < 1:
            raise InputError("robust rule fractions must lie in [0, 1)")

    def failure(self, rob: Robustness, nominal_speed_m_s: float) -> str | None:
        """Why ``rob`` fails the rule (one phrase with its numbers), or ``None`` when it passes."""
        if rob.invalid_fraction > self.max_invalid_fraction:
            return (f"{rob.invalid_fraction:.0%} of {rob.samples} tolerance samples invalid "
                    f"(allowed {self.max_invalid_fraction:.0%})")
        floor = (1 - self.max_speed_drop) * nominal_speed_m_s
        if rob.speed_m_s_p10 < floor:
            return (f"10th percentile speed {rob.speed_m_s_p10 * 100:.2f} cm/s is "
                    f"{1 - rob.speed_m_s_p10 / nominal_speed_m_s:.1%} below the prediction "
                    f"{nominal_speed_m_s * 100:.2f} cm/s (allowed {self.max_speed_drop:.0%})")
        return None

    def text(self) -> str:
        return (f"robust: {'no' if self.max_invalid_fraction == 0 else f'at most {self.max_invalid_fraction:.0%}'} "
                f"invalid tolerance sample(s) and a 10th percentile speed within {self.max_speed_drop:.0%} of the "
                f"prediction")


def summary_lines(rob: Robustness, tol: Tolerances | None = None) -> list[str]:
    """Human lines for ``simulate --robustness`` (display units)."""
    lines = [f"  robustness       {rob.samples} tolerance samples (seed {rob.seed}): "
             f"{rob.invalid_fraction:.0%} invalid, {rob.over_power_fraction:.0%} over the power limit",
             f"    speed          median {rob.speed_m_s_median * 100:.3f}, 10th percentile {rob.speed_m_s_p10 * 100:.3f} cm/s",
             f"    efficiency     median {rob.efficiency_median * 100:.1f}, 10th percentile {rob.efficiency_p10 * 100:.1f} %",
             f"    servo power    median {rob.power_W_median * 1e3:.3f}, 10th percentile {rob.power_W_p10 * 1e3:.3f} mW"]
    if tol is not None:
        lines.append("    tolerances     " + "; ".join(f"{k}: {v}" for k, v in tol.sources.items()))
    return lines


__all__ = ["Tolerances", "tolerances_for", "draw", "perturbed", "Robustness", "robustness", "robustness_batch",
           "sample_batch", "RobustRule", "KEYS", "DEFAULT_SAMPLES", "DEFAULT_SEED", "N_GENES"]
