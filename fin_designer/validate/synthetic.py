"""SYNTHETIC tank trials for the example and the tests: the shipped fins swum on a known "true" robot.

The fake experiment: the named fins of a solutions file swim on a profile whose body drag
coefficient and fin cross-flow drag coefficient differ from the shipped estimates
(:data:`TRUTH`), each fin :attr:`SyntheticSpec.trials` times. Every trial's speed and power are the
model's, times independent log-normal trial-to-trial factors (relative sd
:attr:`SyntheticSpec.speed_sd` and :attr:`SyntheticSpec.power_sd`: tank trials of small robotic
fish repeat to a few per cent). Seeded, so the file is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import msgspec
import numpy as np

from fin_designer.design import stack_genes
from fin_designer.optimize.printed import printed_design
from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim_batch
from fin_designer.profile_keys import field_of

#: The "true" coefficients the synthetic robot swims with (profile file names -> value).
TRUTH = {"body.drag_coefficient": 0.45, "fin.crossflow_drag_coefficient": 0.5}


@dataclass(frozen=True)
class SyntheticSpec:
    truth: dict = field(default_factory=lambda: dict(TRUTH))
    trials: int = 5
    speed_sd: float = 0.03
    power_sd: float = 0.05
    seed: int = 11
    with_power: bool = True


def true_robot(base: RobotProfile, spec: SyntheticSpec) -> RobotProfile:
    return msgspec.structs.replace(base, **{field_of(base, k): v for k, v in spec.truth.items()}, name=f"{base.name}-synthetic-truth")


def generate(solutions, base: RobotProfile, spec: SyntheticSpec = SyntheticSpec()) -> str:
    """The trials CSV text (speeds layout, cm/s and W) for every named solution."""
    robot = true_robot(base, spec)
    genes = stack_genes([printed_design(s) for s in solutions.solutions])  # the printed fins swim
    batch = swim_batch(genes, robot, SwimSettings())
    rng = np.random.default_rng(spec.seed)
    lines = [
        "# SYNTHETIC tank trials: NOT measurements. Written by scripts/make_trials_example.py",
        f"# (seed {spec.seed}): the named fins of {solutions.source or 'the solutions file'} swum by the model "
        "on a 'true' robot",
        "# whose coefficients differ from profiles/robot-14cm.toml, with log-normal trial-to-trial noise",
        f"# (speed sd {spec.speed_sd:.0%}, power sd {spec.power_sd:.0%}, {spec.trials} trials per fin).",
        *(f"# true {k} = {v!r}" for k, v in spec.truth.items()),
        "# Replace this file with your own tank trials (docs/validation.md).",
        "fin,trial,speed_cm_s" + (",power_W" if spec.with_power else ""),
    ]
    for i, sol in enumerate(solutions.solutions):
        for trial in range(1, spec.trials + 1):
            v = batch.speed_m_s[i] * np.exp(rng.normal(0.0, spec.speed_sd)) * 100
            row = f"{sol.name},{trial},{v:.3f}"
            if spec.with_power:
                row += f",{batch.power_W[i] * np.exp(rng.normal(0.0, spec.power_sd)):.4e}"
            lines.append(row)
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class TrackSpec:
    """Fake video tracking: frame rate, jitter, dropped frames, position noise (SI)."""

    fps: float = 30.0
    jitter_s: float = 0.003
    drop_fraction: float = 0.02
    noise_m: float = 3e-4
    end_s: float = 10.2


def generate_tracks(solutions, base: RobotProfile, spec: SyntheticSpec = SyntheticSpec(),
                    track: TrackSpec = TrackSpec()) -> str:
    """A SYNTHETIC tracks CSV (fin, trial, t_s, x_mm, y_mm): the true robot's centre-of-mass path of
    every named fin, one trial scaled by a log-normal speed factor, sampled at jittered frame times
    with dropped frames (empty cells) and tracking noise."""
    from fin_designer.simulate import swim

    robot = true_robot(base, spec)
    rng = np.random.default_rng(spec.seed)
    lines = [
        "# SYNTHETIC video tracks: NOT measurements. Written by scripts/make_trials_example.py --tracks",
        f"# (seed {spec.seed}): centre-of-mass paths of the model on a 'true' robot, {spec.trials} trials per fin,",
        f"# speed sd {spec.speed_sd:.0%}, {track.fps:g} fps +- {track.jitter_s * 1e3:g} ms, "
        f"{track.drop_fraction:.0%} frames dropped, {track.noise_m * 1e3:g} mm tracking noise.",
        *(f"# true {k} = {v!r}" for k, v in spec.truth.items()),
        "fin,trial,t_s,x_mm,y_mm",
    ]
    settings = SwimSettings(duration_s=track.end_s, window_s=track.end_s - 5.0)
    n = int(track.end_s * track.fps) + 1
    for sol in solutions.solutions:
        s = swim(printed_design(sol), robot, settings, series=True).series
        for trial in range(1, spec.trials + 1):
            f = np.exp(rng.normal(0.0, spec.speed_sd))
            t = np.arange(n) / track.fps + rng.uniform(-track.jitter_s, track.jitter_s, n)
            t[0] = 0.0
            t = np.clip(t, 0.0, s.t_s[-1])
            x = np.interp(t, s.t_s, s.x_m) * f + rng.normal(0.0, track.noise_m, n)
            y = np.interp(t, s.t_s, s.y_m) * f + rng.normal(0.0, track.noise_m, n)
            dropped = rng.random(n) < track.drop_fraction
            for k in range(n):
                pos = ",," if dropped[k] and k > 0 else f",{x[k] * 1e3:.2f},{y[k] * 1e3:.2f}"
                lines.append(f"{sol.name},{trial},{t[k]:.4f}{pos}")
    return "\n".join(lines) + "\n"

