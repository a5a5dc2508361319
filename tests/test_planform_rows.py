"""A planform's genes row is read as a planform on every public path: each caller passes the layout
it knows, and a row without one is the six genes or refused, never guessed from its width (a taper
row of 5 segments, 6 + 4 columns, is as wide as a graded row of 3)."""

from types import SimpleNamespace

import numpy as np
import pytest

from fin_designer.checks import design_problems, genome_problems, slender_problem
from fin_designer.design import FinDesign
from fin_designer.errors import InputError
from fin_designer.genome import FAMILIES, HEIGHT, MODULUS, Layout
from fin_designer.optimize.printed import printed_genes
from fin_designer.optimize.robust_select import RobustCheck
from fin_designer.stiffness import gene_axes

TAPER = Layout(5, (HEIGHT,))
#: L = 12 cm: slender at the 3 cm root (3 d = 9 cm), not at the 4.5 cm tip (3 d = 13.5 cm)
ROW = np.array([0.3, 1.5, 0.12, 0.03, 0.5e9, 0.05, 0.034, 0.038, 0.041, 0.045])


def test_a_taper_row_is_as_wide_as_a_graded_row_and_reads_as_a_taper_only_with_its_layout():
    assert TAPER.width == Layout(3).width == ROW.size
    d = FinDesign.from_genes(ROW, TAPER)
    assert d.segment_heights_m == (0.03, 0.034, 0.038, 0.041, 0.045) and not d.graded
    with pytest.raises(InputError, match=r"\(n_designs, 6\)"):
        FinDesign.from_genes(ROW)  # was read as a graded fin of 3 segments, its heights as moduli


def test_the_checks_read_a_taper_row_by_its_layout():
    assert "13.5 cm" in slender_problem(ROW, TAPER)  # the largest (tip) height
    assert genome_problems(ROW, TAPER) == []
    assert design_problems(ROW, (0.1e9, 3e9), layout=TAPER) == [slender_problem(ROW, TAPER)]
    for check in (slender_problem, genome_problems, design_problems):
        with pytest.raises(InputError, match=r"\(n_designs, 6\)"):
            check(ROW)  # was: no slender problem, and modulus_2/3 "outside the genome"


def _calibration(moduli_Pa=(0.2e9, 0.6e9)):
    cores = [SimpleNamespace(modulus_achieved_Pa=e, layers=10 + k, t_inner_m=1e-3) for k, e in enumerate(moduli_Pa)]
    return SimpleNamespace(allowed_cores=lambda printer=None: cores, has_damping=False)


def test_the_printed_part_of_a_taper_row_keeps_its_heights():
    genes, layers = printed_genes(ROW[None, :], _calibration(), layout=TAPER)
    np.testing.assert_array_equal(genes[0, 6:], ROW[6:])  # was: the heights snapped to core moduli
    assert genes[0, 4] == 0.6e9 and layers.tolist() == [11]
    with pytest.raises(InputError):
        printed_genes(ROW[None, :], _calibration())


def test_a_robust_select_skip_names_a_taper_fins_heights():
    rule = SimpleNamespace(failure=lambda rob, speed: "too fragile")
    check = RobustCheck(rule=rule, robot=SimpleNamespace(n_segments=5), genes=ROW[None, :],
                        nominal_speed_m_s=np.array([0.05]), results={0: SimpleNamespace(as_dict=dict)})
    assert not check.accept(0)
    design = check.skipped[0]["design"]
    assert design["height_5_m"] == 0.045 and "modulus_2_Pa" not in design


def test_fig10_axes_of_a_graded_taper_row_are_the_tip_modulus_then_the_tip_height():
    layout = Layout(5, FAMILIES)
    row = layout.pack(ROW[None, :6], {MODULUS: [[0.5e9, 0.4e9, 0.3e9, 0.2e9, 0.1e9]], HEIGHT: [ROW[[3, 6, 7, 8, 9]]],
                                      **{f: [[0.05] * 5] for f in layout.families if f not in (MODULUS, HEIGHT)}})
    values, lo, hi, labels = gene_axes(layout, row, np.arange(6.0), np.arange(6.0) + 1)
    np.testing.assert_array_equal(values[0, 6:], [0.1e9, 0.045])
    np.testing.assert_array_equal(lo[6:], [4.0, 3.0])
    assert labels[3:] == ["d root (cm)", "E root (GPa)", "zeta", "E tip (GPa)", "d tip (cm)"]
    assert gene_axes(Layout(), row[:, :6], np.arange(6.0), np.arange(6.0) + 1)[0].shape == (1, 6)
