"""How a swim is run: duration, evaluation window, the fast path's step control, validity limit."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from fin_designer.errors import InputError

# Settings vector layout read by the numba kernels.
S_DURATION = 0
S_WINDOW = 1
S_SPP = 2
S_MAX_STEP = 3
S_FOLD = 4
N_SETTINGS = 5


@dataclass(frozen=True)
class SwimSettings:
    """Run settings, SI.

    duration_s : simulated time from rest, s (paper: 10 s).
    window_s : the final window the metrics average over, s (paper: 5 s).
    steps_per_period : fast path steps per servo period 1/F (the step is tied to the beat, so slow
        designs take fewer steps); the default keeps speed within 0.5 % of the reference.
    max_step_s : upper bound on the fast path's step, s (matters only for slow beats).
    fold_limit_rad : a joint bending past this angle makes the design invalid (model.md sec. 4).
    reference_rtol, reference_atol : tolerances of the scipy Radau reference path.
    """

    duration_s: float = 10.0
    window_s: float = 5.0
    steps_per_period: int = 60
    max_step_s: float = 0.02
    fold_limit_rad: float = math.pi / 2
    reference_rtol: float = 1e-8
    reference_atol: float = 1e-10

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "steps_per_period":
                if isinstance(value, bool) or int(value) != value or value < 4:
                    raise InputError(f"steps_per_period must be a whole number >= 4, got {value!r}")
                object.__setattr__(self, f.name, int(value))
                continue
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f"{f.name} must be a number, got {value!r}") from None
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{f.name} must be a positive finite number, got {value}")
            object.__setattr__(self, f.name, value)
        if self.window_s > self.duration_s:
            raise InputError(f"window_s ({self.window_s}) must not exceed duration_s ({self.duration_s}); "
                             "shorten the window or lengthen the swim")

    def vector(self) -> np.ndarray:
        """The fields the fast kernel needs, as a float vector (layout S_*)."""
        out = np.empty(N_SETTINGS)
        out[S_DURATION] = self.duration_s
        out[S_WINDOW] = self.window_s
        out[S_SPP] = self.steps_per_period
        out[S_MAX_STEP] = self.max_step_s
        out[S_FOLD] = self.fold_limit_rad
        return out

    def as_dict(self) -> dict:
        return asdict(self)
