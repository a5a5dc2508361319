"""Issue 27, genome: the planform's per-segment heights as one gene family on the genome layout."""

import json
import subprocess
import sys

import numpy as np
import pytest

from fin_designer.design import FinDesign, stack_genes
from fin_designer.errors import InputError
from fin_designer.genome import CORE_FAMILIES, HEIGHT, Layout

BASE = (0.3, 1.5, 0.12, 0.03, 0.5e9, 0.05)
HEIGHTS = (0.03, 0.032, 0.034, 0.036, 0.038)


def _planform(heights=HEIGHTS, **extra):
    return FinDesign(*BASE[:3], heights[0], *BASE[4:], per_segment={"height_m": heights, **extra})


def test_layout_round_trip_genes_design_columns():
    d = _planform()
    assert d.layout == Layout(5, (HEIGHT,)) and d.segment_heights_m == HEIGHTS
    assert d.gene_names[6:] == ("height_2_m", "height_3_m", "height_4_m", "height_5_m")
    assert FinDesign.from_genes(d.to_genes(), d.layout) == d
    assert FinDesign.from_dict(d.as_dict()) == d          # the CSV / store columns name the layout
    assert Layout.of_table(d.as_dict()) == d.layout
    assert Layout.of_row(d.layout.width, 5) == d.layout   # a row's width on a known fin names its layout
    assert list(d.display())[6:] == ["height_2_cm", "height_3_cm", "height_4_cm", "height_5_cm"]
    assert dict(d.per_segment).get("height_m") == HEIGHTS
    graded = _planform(modulus_Pa=(0.5e9,) * 5, damping_ratio=(0.05,) * 5)
    assert graded.layout.families == CORE_FAMILIES + (HEIGHT,)
    assert FinDesign.from_dict(graded.as_dict()) == graded
    with pytest.raises(InputError, match="segment 1"):
        FinDesign(*BASE, per_segment={"height_m": (0.04,) + HEIGHTS[1:]})
    with pytest.raises(InputError, match="cannot vary"):
        FinDesign(*BASE, per_segment={"length_m": (0.1, 0.1)})


def test_equal_heights_swim_bitwise_like_the_rectangle():
    from fin_designer.simulate import swim, swim_batch

    rect = FinDesign(*BASE)
    flat = _planform(heights=(BASE[3],) * 5)
    rows = stack_genes([rect, flat, _planform()])
    assert rows.shape == (3, 10)
    b = swim_batch(rows)
    one = swim_batch(np.array([BASE]))
    for k in ("speed_m_s", "power_W", "efficiency"):
        assert getattr(b, k)[0] == getattr(b, k)[1] == getattr(one, k)[0]
    assert swim(flat).speed_m_s == swim(rect).speed_m_s
    explicit = swim_batch(np.array([BASE]), heights_m=np.array([HEIGHTS]))
    assert b.speed_m_s[2] == explicit.speed_m_s[0] != b.speed_m_s[0]
    assert swim(_planform()).speed_m_s == explicit.speed_m_s[0]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fin_designer", *args], capture_output=True, text=True)


def test_simulate_segment_height_equals_swim_batch_heights():
    from fin_designer.simulate import swim_batch

    out = _cli("simulate", "--amplitude", "0.3", "--frequency", "1.5", "--length", "12", "--modulus", "0.5",
               "--damping", "0.05", "--segment-height", ",".join(f"{h * 100:g}" for h in HEIGHTS), "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    cm = np.array([[float(f"{h * 100:g}") / 100 for h in HEIGHTS]])
    want = swim_batch(np.array([BASE]), heights_m=cm)
    assert got["speed_m_s"] == pytest.approx(float(want.speed_m_s[0]), rel=1e-14)
    assert got["power_W"] == pytest.approx(float(want.power_W[0]), rel=1e-14)
    bad = _cli("simulate", "--amplitude", "0.3", "--frequency", "1.5", "--length", "12", "--modulus", "0.5",
               "--damping", "0.05", "--segment-height", "3,3")
    assert bad.returncode != 0 and "--segment-height has 2 values" in bad.stderr and "Traceback" not in bad.stderr


def test_reference_path_takes_the_heights():
    from fin_designer.simulate import SwimSettings, swim

    s = SwimSettings(duration_s=1.0, window_s=0.5)
    fast, ref = (swim(_planform(), settings=s, method=m) for m in ("fast", "reference"))
    rect = swim(FinDesign(*BASE), settings=s, method="reference")
    assert ref.speed_m_s == pytest.approx(fast.speed_m_s, rel=2e-2)
    assert ref.speed_m_s != rect.speed_m_s


def test_slender_rule_uses_the_largest_height():
    from fin_designer.checks import slender_problem

    d = _planform(heights=(0.03, 0.03, 0.03, 0.03, 0.045))
    assert "13.5 cm" in slender_problem(d.to_genes(), d.layout)
    assert slender_problem(FinDesign(*BASE).to_genes()) is None


def test_export_refuses_a_planform(tmp_path):
    from fin_designer.export import export_solution
    from fin_designer.optimize.solutions import NamedSolution

    with pytest.raises(InputError, match="planform fin.*export a rectangle"):
        export_solution(NamedSolution("Taper1", _planform()), tmp_path)
