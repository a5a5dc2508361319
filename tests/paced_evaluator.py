"""An evaluator for the lost-cluster test (tests/test_lost_cluster.py): ZDT1
(:func:`fin_designer.optimize.testproblems.zdt1`, results bit-identical to it) that takes at least
:data:`PACE_S` per batch. No kernel to compile in the Dask worker, so the study starts within
seconds even on a loaded machine; the pace keeps it running long enough to be interrupted
mid-study, however fast the machine. Not a test module (no ``test_`` prefix): imported by name in
the worker and the optimize process through ``PYTHONPATH``."""

from __future__ import annotations

import time

from fin_designer.optimize.testproblems import zdt1

PACE_S = 0.05


def paced_zdt1(genes, robot=None):
    time.sleep(PACE_S)
    return zdt1(genes, robot)
