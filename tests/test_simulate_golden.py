"""Today's swims pinned: tests/golden/simulate.csv (made by tests/golden/make_simulate_golden.py).

The fast path's numbers for fixed designs (the shipped named fins, uniform and graded, the genome's
corners and seeded random designs) must stay what they were when the file was written. The file
was written on one machine; another machine's libm (atan2) and compiler may change the last bits
of a swim, so the numbers are compared at a stated tolerance, never bit for bit: 1e-9 relative
(a model change moves them by far more; the kernel's own rounding across machines by ~1e-13).
Validity and the row's shape are compared exactly: every row keeps 0.1 rad from the fold limit.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fin_designer.robot import load_robot
from fin_designer.simulate import SwimSettings, swim_batch
from tests.conftest import ROOT

GOLDEN = ROOT / "tests" / "golden" / "simulate.csv"
RTOL = 1e-9


def _rows():
    with GOLDEN.open(newline="") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    reader = csv.reader(lines)
    header = next(reader)
    return header, [r for r in reader]


def test_the_golden_file_holds_uniform_and_graded_designs():
    header, rows = _rows()
    width = header.index("speed_m_s")
    graded = [r for r in rows if r[width - 1] != ""]
    assert len(rows) >= 30 and len(graded) >= 3 and len(rows) - len(graded) >= 20


@pytest.mark.parametrize("kind", ["uniform", "graded"])
def test_todays_swims_are_the_golden_numbers(kind):
    header, rows = _rows()
    width = header.index("speed_m_s")
    metrics = header[width:]
    rows = [r for r in rows if (r[width - 1] != "") == (kind == "graded")]
    genes = np.array([[float(x) for x in r[:width] if x != ""] for r in rows])
    want = np.array([[float(x) for x in r[width:]] for r in rows])
    got = swim_batch(genes, load_robot(), SwimSettings())
    assert got.valid.all()
    for j, m in enumerate(metrics):
        np.testing.assert_allclose(getattr(got, m), want[:, j], rtol=RTOL, atol=0,
                                   err_msg=f"{m} moved from tests/golden/simulate.csv")
