"""``swim_batch`` with the previous kernel (one design per thread, :mod:`scalar_batch`), as a study evaluator.

For timing a study against the lane kernel with everything else equal (run from the repository
root; the workers import it by name):

    PYTHONPATH=benchmarks fin-designer optimize --out runs/old --seed 2014 --generations 100 \\
        --workers 2 --evaluator baseline_evaluator:swim_batch

The two kernels give bitwise equal swims (tests/test_simulate_lanes.py), so the study's
evaluations are the same as with the default evaluator.
"""

from __future__ import annotations

from scalar_batch import swim_batch

__all__ = ["swim_batch"]
