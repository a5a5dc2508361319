"""How a swim is run: duration, evaluation window, the fast path's step control, validity limit."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from fin_designer.errors import InputError, positive, require

# Settings vector layout read by the numba kernels: these fields, in this order (:meth:`SwimSettings.vector`).
_VECTOR = ("duration_s", "window_s", "steps_per_period", "max_step_s", "fold_limit_rad")
(S_DURATION, S_WINDOW, S_SPP, S_MAX_STEP, S_FOLD) = range(len(_VECTOR))

#: Longest swim a run may ask for, s: 60 paper swims. A longer one ties the process up in one
#: uninterruptible kernel call (Ctrl-C waits for it) for no physical gain, the robot being at
#: steady speed after a few seconds.
MAX_DURATION_S = 600.0
#: Shortest averaging window, s: ten steps of the fast path at its largest step, so the metrics
#: average something. (A window of one step reports a meaningless "valid" design.)
MIN_WINDOW_S = 0.2


@dataclass(frozen=True)
class SwimSettings:
    """Run settings, SI.

    duration_s : simulated time from rest, s (paper: 10 s); at most :data:`MAX_DURATION_S`.
    window_s : the final window the metrics average over, s (paper: 5 s); at least
        :data:`MIN_WINDOW_S`.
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
                require(not isinstance(value, bool) and int(value) == value and value >= 4, f.name,
                        "a whole number >= 4", value)
                object.__setattr__(self, f.name, int(value))
                continue
            object.__setattr__(self, f.name, positive(value, f.name))
        if self.duration_s > MAX_DURATION_S:
            raise InputError(f"duration_s {self.duration_s:g} s is longer than the {MAX_DURATION_S:g} s a swim may "
                             "last; the robot reaches steady speed within seconds, use 10 s (the paper's)")
        if self.window_s < MIN_WINDOW_S:
            raise InputError(f"window_s {self.window_s:g} s is shorter than {MIN_WINDOW_S:g} s, too short to "
                             "average a swim over; use at least a few beats (the paper's is 5 s)")
        if self.window_s > self.duration_s:
            raise InputError(f"window_s ({self.window_s}) must not exceed duration_s ({self.duration_s}); "
                             "shorten the window or lengthen the swim")

    def vector(self) -> np.ndarray:
        """The fields the fast kernel needs, as a float vector (layout S_*)."""
        return np.array([getattr(self, f) for f in _VECTOR], dtype=np.float64)

    def as_dict(self) -> dict:
        return asdict(self)
