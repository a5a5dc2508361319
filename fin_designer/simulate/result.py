"""What a swim returns: :class:`SwimResult` for one design, :class:`BatchResult` for many."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, make_dataclass

import numpy as np

from fin_designer.checks import feasible, infeasibility
from fin_designer.design import DISPLAY_UNITS, FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate.evaluate import METRIC_NAMES, PATH_NAMES, shown
from fin_designer.simulate.settings import SwimSettings

#: Scalar fields shared by SwimResult and BatchResult (SI): the window metrics, then validity.
SCALARS: tuple[str, ...] = (*METRIC_NAMES, "servo_envelope_use", *PATH_NAMES, "valid", "violation")


@dataclass(frozen=True)
class SwimSeries:
    """Time series of one swim, SI. Shapes (n_t,) except q_rad (n_t, N).

    power_W is the fin's rate of working on the water in the frame translating with the centre of
    mass, -sum f . (v - V_C); thrust_N the fin force along the window's swimming direction d_hat
    (both from the instantaneous accelerations, for plotting); shaft_power_W the servo's shaft
    power tau dtheta0/dt (signed).
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    psi_rad: np.ndarray
    q_rad: np.ndarray
    power_W: np.ndarray
    thrust_N: np.ndarray
    shaft_power_W: np.ndarray

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name).tolist() for f in fields(self)}


class _SwimResult:
    """One design's evaluation (model.md section 3), SI.

    speed_m_s : net displacement over the final window / window length.
    efficiency : effective power / power_W, NaN when invalid.
    power_W : window mean of the servo's shaft power tau dtheta0/dt by the robot's accounting:
        its positive part (default; a servo does not regenerate) or signed (``[servo]
        regenerative = true``). Eq. 4's MAX_POWER bounds it.
    effective_power_W : window mean of (F_T . d_hat)(V_C . d_hat) (useful power).
    froude_efficiency : effective power / fin_power_W.
    fin_power_W : window mean of the fin's rate of working on the water, -sum f . (v - V_C),
        velocities relative to the centre of mass's translation (signed; wake + useful power).
    wake_power_W : window mean of -sum f . v with absolute velocities: the power left in the wake
        (= fin_power_W - mean F_T . V_C).
    shaft_power_positive_W, shaft_power_signed_W : both servo accountings (power_W is one).
    peak_torque_N_m, peak_shaft_speed_rad_s : largest |tau| and |dtheta0/dt| in the window.
    window_speed_change : 2 (s2 - s1) / (s1 + s2), the net speeds over the window's two halves:
        how settled the swim is (> 0: still accelerating).
    cost_of_transport : power_W / (m g speed_m_s), m the robot's body mass, dimensionless; NaN
        when invalid or at rest.
    servo_envelope_use : peak torque / stall torque + peak speed / no-load speed (> 1: beyond the
        servo's torque-speed envelope; conservative).
    thrust_N : window mean of F_T . d_hat.
    heading_drift_rad : psi(end) - psi(window start): the yaw oscillation's phase difference
        between two instants, not a drift (kept under its stored name; see path_turn_rad).
    max_joint_angle_rad : largest |q_i| reached.
    path_direction_rad : direction of the window's net displacement (the paper's d_5to10s)
        from +X, which is the start heading of a swim from rest; in (-pi, pi].
    path_turn_rad : direction of the displacement over the window's second half minus that over
        its first half: 0 on a straight path, the turn a circling fish shows.
    valid : False when the state went non-finite, a joint folded past the limit, or the power
        balance left the model (efficiency >= 1 or power <= 0; docs/model.md section 3).
    violation : 0 when valid, else graded > 0 (evaluate.metrics).
    failure : why it is invalid, e.g. "joint 3 folded past 90 deg at t=0.42 s"; None when valid.
    method, n_steps : which integrator ran and how many steps it took.
    """

    def to_dict(self, *, series: bool = True) -> dict:
        """Everything needed to reproduce and read the run, SI, JSON-able (NaN stays float)."""
        out = {name: (bool(v) if name == "valid" else float(v)) for name in SCALARS for v in [getattr(self, name)]}
        out.update(failure=self.failure, method=self.method, n_steps=int(self.n_steps),
                   design=self.design.as_dict(), robot=self.robot.as_dict(), settings=self.settings.as_dict())
        if series and self.series is not None:
            out["series"] = self.series.to_dict()
        return out

    def feasibility(self) -> dict:
        """The optimiser's verdict on this swim (:func:`fin_designer.checks.feasible`): feasible, why
        not, and the power as a fraction of the robot's limit."""
        limit = self.robot.max_power_W
        genes = self.design.to_genes()
        ok = bool(feasible(genes[None, :], [self.valid], [self.power_W], limit, self.design.layout)[0])
        why = infeasibility(genes, self.valid, self.power_W, limit, self.failure or "", self.design.layout)
        return {"feasible": ok, "power_fraction_of_limit": self.power_W / limit, "infeasible_because": why}

    def summary(self, extra=None) -> str:
        """The swim as `fin-designer simulate` prints it (display units); ``extra``: its
        :meth:`feasibility`, which adds the limit's share and the verdict."""
        d = self.design
        genes = ", ".join(f"{u.symbol} {u.show(getattr(d, g)):.3g}" + (f" {u.unit}" if u.unit else "")
                          for g, u in DISPLAY_UNITS.items())
        head = (f"{genes} on {self.robot.name} ({self.method} path, last {self.settings.window_s:g} s of "
                f"{self.settings.duration_s:g} s)")
        # a graded fin: every segment's E and zeta (the six genes show segment 1's)
        head += d.layout.segments_text(d.to_genes())
        if not self.valid:
            return (f"{head}\n  INVALID design: {self.failure}\n  largest joint angle "
                    f"{math.degrees(self.max_joint_angle_rad):.1f} deg")
        lines = [
            head,
            f"  speed            {shown('speed_m_s', self.speed_m_s):.3f} cm/s",
            f"  efficiency       {shown('efficiency', self.efficiency):.1f} %",
            f"  servo power      {shown('power_W', self.power_W):.3f} mW "
            f"({'signed mean: regenerative servo' if self.robot.servo_regenerative else 'mean of the positive part'}; "
            f"signed {shown('power_W', self.shaft_power_signed_W):.3f} mW; "
            f"limit {shown('power_W', self.robot.max_power_W):.3g} mW)",
            f"  fin power        {shown('power_W', self.fin_power_W):.3f} mW "
            f"(useful {shown('power_W', self.effective_power_W):.3f} mW, "
            f"wake {shown('power_W', self.wake_power_W):.3f} mW; Froude efficiency "
            f"{shown('efficiency', self.froude_efficiency):.1f} %)",
            f"  servo peaks      {self.peak_torque_N_m * 1e3:.3f} mN m, {self.peak_shaft_speed_rad_s:.3f} rad/s "
            f"(envelope use {self.servo_envelope_use:.2f})",
            f"  of the limit     {extra['power_fraction_of_limit'] * 100:.0f} %" if extra else "",
            (f"  feasible         {'yes' if extra['feasible'] else 'NO: ' + '; '.join(extra['infeasible_because'])}"
             if extra else ""),
            (f"  cost of transport {self.cost_of_transport:.4g} (power / (m g U), m {self.robot.body_mass_kg:g} kg)"),
            f"  thrust           {shown('thrust_N', self.thrust_N):.3f} mN",
            f"  path direction   {math.degrees(self.path_direction_rad):+.2f} deg from the start heading "
            f"(the last {self.settings.window_s:g} s' mean path, the paper's d_5to10s)",
            f"  path turn        {math.degrees(self.path_turn_rad):+.2f} deg (second half of the window against the "
            "first; 0 on a straight path)",
            f"  yaw phase        {math.degrees(self.heading_drift_rad):+.2f} deg (psi at the end minus psi at the "
            "window's start: the yaw oscillation, not a drift)",
            f"  max joint angle  {math.degrees(self.max_joint_angle_rad):.2f} deg",
        ]
        return "\n".join(line for line in lines if line)


class _BatchResult:
    """Evaluations of n designs: every field an array of shape (n,) (``valid`` bool, rest float).

    Objective fields are NaN where ``valid`` is False; ``violation`` is 0 exactly where valid.
    ``failure_code`` is 0 valid, 1 folded, 2 non-finite, 3 power balance outside the model
    (efficiency >= 1 or power <= 0); ``t_end_s`` where integration stopped.
    """

    def __len__(self) -> int:
        return int(self.speed_m_s.shape[0])


def _declare(name: str, methods: type, scalar, extra: list) -> type:
    """The frozen dataclass ``name``: a ``scalar`` field per name of :data:`SCALARS` (``valid`` a
    bool), then ``extra`` (make_dataclass specs), with the methods and docstring of ``methods``."""
    specs = [(f, bool if f == "valid" and scalar is float else scalar) for f in SCALARS] + extra
    cls = make_dataclass(name, specs, bases=(methods,), frozen=True, namespace={"__module__": __name__})
    cls.__doc__ = methods.__doc__
    return cls


SwimResult = _declare("SwimResult", _SwimResult, float, [
    ("failure", "str | None"), ("design", FinDesign), ("robot", RobotProfile), ("settings", SwimSettings),
    ("method", str, field(default="fast")), ("n_steps", int, field(default=0)),
    ("series", "SwimSeries | None", field(default=None))])
BatchResult = _declare("BatchResult", _BatchResult, np.ndarray, [("failure_code", np.ndarray), ("t_end_s", np.ndarray)])
