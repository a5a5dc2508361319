import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fin_designer.design import GENE_LOWER, GENE_NAMES, GENE_UPPER, FinDesign, check_genes, gene_index
from fin_designer.checks import genome_problems
from fin_designer.errors import InputError


@given(st.lists(st.floats(0, 1), min_size=6, max_size=6))
def test_genes_round_trip(u):
    genes = GENE_LOWER + np.array(u) * (GENE_UPPER - GENE_LOWER)
    d = FinDesign.from_genes(genes)
    np.testing.assert_array_equal(d.to_genes(), genes)
    assert genome_problems(genes) == []  # inside the genome box
    back = FinDesign.from_display(**d.display())
    np.testing.assert_allclose(back.to_genes(), genes, rtol=1e-12)


def test_display_units():
    d = FinDesign(0.3, 1.0, 0.098, 0.031, 1.94e9, 0.29)
    shown = d.display()
    assert shown["length_cm"] == pytest.approx(9.8) and shown["modulus_GPa"] == pytest.approx(1.94)


@pytest.mark.parametrize("bad", [dict(length_m=-1), dict(modulus_Pa=float("nan")), dict(frequency_Hz="x")])
def test_invalid_designs_rejected(bad):
    kw = dict(amplitude_rad=0.3, frequency_Hz=1.0, length_m=0.1, height_m=0.03, modulus_Pa=1e9, damping_ratio=0.1)
    kw.update(bad)
    with pytest.raises(InputError):
        FinDesign(**kw)


def test_check_genes_shapes():
    assert check_genes(np.zeros(6)).shape == (1, 6)
    with pytest.raises(InputError):
        check_genes(np.zeros((3, 5)))


def test_gene_index_is_the_column_of_each_named_gene():
    d = FinDesign(0.3, 1.0, 0.098, 0.031, 1.94e9, 0.29)
    genes = d.to_genes()
    for name in GENE_NAMES:
        assert genes[gene_index(name)] == getattr(d, name)
    with pytest.raises(InputError, match="unknown gene 'modulus_GPa'.*modulus_Pa"):
        gene_index("modulus_GPa")
