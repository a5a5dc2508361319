"""Window metrics of one evaluation (model.md section 3), shared by the fast and reference paths.

Both integrators return, per design, a "raw" row of window quantities (layout RAW_*): the
centre-of-mass position at the window's start, middle and end and its heading, and window
integrals of the fin power P_abs = -sum f . v (absolute velocities), of the tensor F_T (x) V_C, of
F_T and of the servo's shaft power P_s = tau dtheta0/dt (signed, and its positive part), plus the
window's peak |tau| and |dtheta0/dt|. The metrics follow from those alone:

    speed       = |r_C(T) - r_C(T - W)| / W,   d_hat = (r_C(T) - r_C(T - W)) / |...|
    power       = (1/W) int max(P_s, 0) dt      (servo pays positive work; the default)
                  (1/W) int P_s dt              (regenerative servo, robot [servo] regenerative)
    eff. power  = (1/W) int (F_T . d_hat)(V_C . d_hat) dt = d_hat^T [(1/W) int F_T V_C^T dt] d_hat
    efficiency  = eff. power / power
    fin power   = (1/W) int (P_abs + F_T . V_C) dt = (1/W) int -sum f . (v - V_C) dt   (signed)
    Froude eff. = eff. power / fin power
    wake power  = (1/W) int P_abs dt
    thrust      = (1/W) int F_T . d_hat dt
    window speed change = 2 (s2 - s1) / (s1 + s2), s1, s2 the net speeds over the window's halves
    cost of transport   = power / (m g speed), m the robot's body mass (``body_mass_kg``), g standard
                          gravity; dimensionless, NaN for a fish at rest (speed 0)
The tensor form lets d_hat, known only at the end, be applied after the integration; the trace
of the same tensor is int F_T . V_C dt.

Total power is the servo's shaft power [choice]: the fin's signed rate of working credits the
servo with the power the water hands back each beat, which made "bigger is better" the optimum;
docs/model.md section 3 gives the reasons and the energy balance (dynamics.stored_energy). With
P_abs alone in the denominator an "efficiency" is T U / E = eta / (1 - eta), unbounded above.
"""

from __future__ import annotations

import numpy as np

from fin_designer.quantities import METRICS

STATUS_OK = 0
STATUS_FOLDED = 1
STATUS_NONFINITE = 2
STATUS_POWER = 3  # set by metrics(), never by an integrator

(RAW_STATUS, RAW_T_END, RAW_X0, RAW_Y0, RAW_PSI0, RAW_X1, RAW_Y1, RAW_PSI1, RAW_EP, RAW_TXX,
 RAW_TXY, RAW_TYX, RAW_TYY, RAW_FX, RAW_FY, RAW_QMAX, RAW_NSTEPS, RAW_JOINT, RAW_SHAFT, RAW_SHAFT_POS,
 RAW_TAU_PEAK, RAW_OM_PEAK, RAW_XM, RAW_YM, RAW_TMID) = range(25)
N_RAW = 25

#: Window quantities reported beside METRIC_NAMES but not stored with a study (the store's
#: columns follow METRIC_NAMES): the direction of the window's mean path and its turn.
PATH_NAMES = ("path_direction_rad", "path_turn_rad")
#: The metrics :func:`metrics` computes and a study stores, in fin_designer.quantities.METRICS's
#: order (the one place they are written): all but the servo envelope (the robot's) and the path.
METRIC_NAMES: tuple[str, ...] = tuple(n for n in METRICS if n not in ("servo_envelope_use", *PATH_NAMES))

#: Standard acceleration of gravity, m/s^2 (3rd CGPM, 1901; exact by definition).
STANDARD_GRAVITY_M_S2 = 9.80665

#: How each metric is shown to people: name -> (display name, factor from SI, display unit; "" =
#: dimensionless): a view of fin_designer.quantities.METRICS, the one place it is written.
METRIC_DISPLAY: dict[str, tuple[str, float, str]] = {q.name: (q.shown, q.factor, q.unit) for q in METRICS.values()}


def _wrapped(angle):
    """An angle in (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), 2 * np.pi)


def metric_label(name: str) -> str:
    """``"speed (cm/s)"``: a metric's display name with its display unit (axis labels, headers);
    ``"cost of transport (dimensionless)"`` for a pure number."""
    shown, _, unit = METRIC_DISPLAY[name]
    return f"{shown} ({unit or 'dimensionless'})"


def shown(name: str, si_value):
    """A metric's SI value in its display unit (``METRIC_DISPLAY``): shown("speed_m_s", 0.05) = 5.0."""
    return si_value * METRIC_DISPLAY[name][1]


def metric_si(name: str, display_value):
    """A display value back in SI, one correctly rounded operation by an exact integer (as
    ``quantities.Quantity.si``): metric_si("power_W", 2.66) is the float nearest 2.66e-3."""
    factor = METRIC_DISPLAY[name][1]
    return display_value / factor if factor >= 1 else display_value * round(1.0 / factor)


def cost_of_transport(power_W, speed_m_s, body_mass_kg: float) -> np.ndarray:
    """Dimensionless cost of transport power / (m g U); NaN where the fish does not move (U <= 0)
    or either input is unknown."""
    power, speed = np.asarray(power_W, dtype=float), np.asarray(speed_m_s, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(speed > 0, power / (body_mass_kg * STANDARD_GRAVITY_M_S2 * np.where(speed > 0, speed, 1.0)),
                        np.nan)


#: Reported even for an invalid design (they describe how it failed, not how well it swims).
_UNMASKED = ("max_joint_angle_rad",)


def metrics(raw: np.ndarray, window_s: float, duration_s: float, fold_limit_rad: float,
            regenerative: bool = False, body_mass_kg: float | None = None) -> dict[str, np.ndarray]:
    """Metrics of every row of ``raw`` (shape (n, N_RAW)); returns arrays of shape (n,).

    ``regenerative`` (the robot profile's ``[servo] regenerative``) picks the accounting of
    ``power_W`` (the module docstring's formulas); ``cost_of_transport`` needs the robot's
    ``body_mass_kg`` (NaN without it). Each is one value, or per row an array of shape (n,) for
    a batch of several robots.

    Invalid rows get NaN objectives, ``valid`` False and a graded ``violation`` (0 exactly when
    valid; earlier and worse failures weigh more):

    - power balance outside the model [choice]: efficiency >= 1 or total power <= 0 while the
      fin moves, 0.5 + 0.5 min(efficiency - 1, 1) in [0.5, 1] (1 when power <= 0);
    - folded: 1 + (time left)/T + 0.01 min(max|q|/limit - 1, 1) in [1, 2.01] (the overshoot is
      only a tie-break: a fold is a snap-through, how far past the limit the last step lands
      says little);
    - non-finite: 3 + (time left)/T in [3, 4].
    A fin at rest (no power, no effective power) is valid with efficiency 0.
    """
    raw = np.atleast_2d(np.asarray(raw, dtype=float))
    status = raw[:, RAW_STATUS].astype(np.int64)
    dx = raw[:, RAW_X1] - raw[:, RAW_X0]
    dy = raw[:, RAW_Y1] - raw[:, RAW_Y0]
    dist = np.hypot(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        # At rest (A = 0) there is no displacement; the body axis stands in for d_hat.
        moving = dist > 0
        psi1 = raw[:, RAW_PSI1]
        ux = np.where(moving, dx / np.where(moving, dist, 1.0), np.cos(psi1))
        uy = np.where(moving, dy / np.where(moving, dist, 1.0), np.sin(psi1))
        wake_power = raw[:, RAW_EP] / window_s
        fin_power = wake_power + (raw[:, RAW_TXX] + raw[:, RAW_TYY]) / window_s
        eff_power = (ux * ux * raw[:, RAW_TXX] + ux * uy * (raw[:, RAW_TXY] + raw[:, RAW_TYX])
                     + uy * uy * raw[:, RAW_TYY]) / window_s
        shaft_signed = raw[:, RAW_SHAFT] / window_s
        shaft_positive = raw[:, RAW_SHAFT_POS] / window_s
        if np.ndim(regenerative):  # per row (a batch of several robots)
            power = np.where(regenerative, shaft_signed, shaft_positive)
        else:
            power = shaft_signed if regenerative else shaft_positive
        at_rest = (power == 0) & (eff_power == 0)
        efficiency = _ratio(eff_power, power, at_rest)
        froude = _ratio(eff_power, fin_power, at_rest)
        thrust = (ux * raw[:, RAW_FX] + uy * raw[:, RAW_FY]) / window_s
        t_win = duration_s - window_s
        first = np.hypot(raw[:, RAW_XM] - raw[:, RAW_X0], raw[:, RAW_YM] - raw[:, RAW_Y0]) / (raw[:, RAW_TMID] - t_win)
        second = np.hypot(raw[:, RAW_X1] - raw[:, RAW_XM], raw[:, RAW_Y1] - raw[:, RAW_YM]) / (duration_s - raw[:, RAW_TMID])
        change = np.where(first + second > 0, 2.0 * (second - first) / (first + second), 0.0)
    unphysical = (status == STATUS_OK) & ~at_rest & ~(efficiency < 1.0)
    status = np.where(unphysical, STATUS_POWER, status)
    valid = status == STATUS_OK
    out = {
        "speed_m_s": dist / window_s,
        "efficiency": efficiency,
        "power_W": power,
        "effective_power_W": eff_power,
        "froude_efficiency": froude,
        "fin_power_W": fin_power,
        "wake_power_W": wake_power,
        "shaft_power_positive_W": shaft_positive,
        "shaft_power_signed_W": shaft_signed,
        "peak_torque_N_m": raw[:, RAW_TAU_PEAK].copy(),
        "peak_shaft_speed_rad_s": raw[:, RAW_OM_PEAK].copy(),
        "window_speed_change": change,
        "cost_of_transport": (cost_of_transport(power, dist / window_s, body_mass_kg)
                              if body_mass_kg is not None and np.all(body_mass_kg)
                              else np.full(len(raw), np.nan)),
        "thrust_N": thrust,
        "heading_drift_rad": raw[:, RAW_PSI1] - raw[:, RAW_PSI0],
        "max_joint_angle_rad": raw[:, RAW_QMAX].copy(),
    }
    # The paper's d_5to10s: the direction of the window's net displacement, relative to the start
    # heading (psi = 0 at rest, t = 0: the swim starts pointing along +X); and its turn: the
    # direction over the window's second half minus that over its first half (0 on a straight
    # path; a fish that swims a circle shows it, while psi(end) - psi(start) only sees the yaw
    # oscillation's phase).
    with np.errstate(invalid="ignore"):
        out["path_direction_rad"] = np.where(moving, np.arctan2(dy, dx), np.nan)
        first_dir = np.arctan2(raw[:, RAW_YM] - raw[:, RAW_Y0], raw[:, RAW_XM] - raw[:, RAW_X0])
        second_dir = np.arctan2(raw[:, RAW_Y1] - raw[:, RAW_YM], raw[:, RAW_X1] - raw[:, RAW_XM])
        out["path_turn_rad"] = np.where(moving, _wrapped(second_dir - first_dir), np.nan)
    out["unmasked_efficiency"] = efficiency
    out["unmasked_power_W"] = power
    for name in (*METRIC_NAMES, *PATH_NAMES):
        if name not in _UNMASKED:
            out[name] = np.where(valid, out[name], np.nan)
    left = np.clip((duration_s - raw[:, RAW_T_END]) / duration_s, 0.0, 1.0)
    fold_excess = np.clip(np.nan_to_num(raw[:, RAW_QMAX] / fold_limit_rad - 1.0, nan=1.0), 0.0, 1.0)
    with np.errstate(invalid="ignore"):
        power_excess = 0.5 + 0.5 * np.clip(np.nan_to_num(efficiency - 1.0, nan=1.0, posinf=1.0), 0.0, 1.0)
    violation = np.select([status == STATUS_POWER, status == STATUS_FOLDED],
                          [power_excess, 1.0 + left + 0.01 * fold_excess], 3.0 + left)
    out["violation"] = np.where(valid, 0.0, violation)
    out["valid"] = valid
    out["t_end_s"] = raw[:, RAW_T_END].copy()
    out["status"] = status
    return out


def envelope_use(peak_torque_N_m, peak_speed_rad_s, stall_torque_N_m: float, no_load_speed_rad_s: float):
    """How much of a DC servo's linear torque-speed envelope tau <= tau_stall (1 - |omega| / omega_0)
    the swim uses: peak |tau| / tau_stall + peak |omega| / omega_0 (> 1: outside it). The two peaks
    need not coincide in time, so this is a conservative (upper) measure."""
    return np.asarray(peak_torque_N_m) / stall_torque_N_m + np.asarray(peak_speed_rad_s) / no_load_speed_rad_s


def _ratio(num: np.ndarray, den: np.ndarray, at_rest: np.ndarray) -> np.ndarray:
    """num / den where den > 0; 0 for a fin at rest; +inf otherwise (flagged by the validity check)."""
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.where(at_rest, 0.0, np.inf))


def failure_text(status: int, t_end_s: float, joint: int, fold_limit_rad: float,
                 efficiency: float = float("nan"), power_W: float = float("nan")) -> str | None:
    """The one-line reason a design is invalid (None when valid); ``joint`` is 1-based."""
    if status == STATUS_OK:
        return None
    if status == STATUS_FOLDED:
        return f"joint {joint} folded past {np.degrees(fold_limit_rad):.0f} deg at t={t_end_s:.3g} s"
    if status == STATUS_POWER:
        if power_W <= 0:
            return (f"shaft power {power_W * 1e3:.3g} mW <= 0: the water drives the fin, outside the "
                    "model's validity (typically a small, stiff, slow beat)")
        return (f"efficiency {efficiency:.3g} >= 1: outside the model's validity (typically a small, "
                "stiff, slow beat)")
    return f"state non-finite at t={t_end_s:.3g} s"
