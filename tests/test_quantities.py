"""Issue 26 item 3: one table of quantities (fin_designer/quantities.py) gives name, unit, display
and plausible range; the older tables are views of it."""

from __future__ import annotations

import math

import pytest

from fin_designer.cli._common import GENE_AT_MOST, SI_SUFFIXES
from fin_designer.genome import DISPLAY_UNITS, GENE_LOWER, GENE_NAMES, GENE_UPPER
from fin_designer.quantities import GENES, METRICS, UNITS, factors
from fin_designer.simulate.evaluate import METRIC_DISPLAY, METRIC_NAMES


def test_every_unit_converts_to_an_si_unit_of_the_table():
    for key, unit in UNITS.items():
        assert UNITS[unit.si].si == unit.si and UNITS[unit.si].to_si == 1.0, key
        assert unit.to_si > 0 and math.isfinite(unit.to_si), key


def test_exact_definitions():
    assert UNITS["in"].to_si == 0.0254 and UNITS["deg"].to_si == math.pi / 180
    assert UNITS["lbf"].to_si == pytest.approx(0.45359237 * 9.80665, rel=1e-15)
    assert factors("m", "cm", "mm") == {"m": 1.0, "cm": 0.01, "mm": 0.001}


def test_json_suffixes_are_display_units_of_the_table():
    for suffix, si, factor in SI_SUFFIXES:
        unit = UNITS[suffix[1:]]
        assert (si, factor) == ("_" + unit.si, unit.to_si) and unit.to_si != 1.0, suffix


def test_genes_and_metrics_are_the_views():
    assert tuple(GENES) == GENE_NAMES and DISPLAY_UNITS == GENES
    assert [DISPLAY_UNITS[g].column for g in GENE_NAMES] == ["amplitude_rad", "frequency_Hz", "length_cm", "height_cm",
                                                            "modulus_GPa", "damping_ratio"]
    assert list(GENE_LOWER) == [GENES[g].low for g in GENE_NAMES] and list(GENE_UPPER) == [GENES[g].high for g in GENE_NAMES]
    assert all(q.low < q.high < q.most for q in GENES.values())
    assert set(METRIC_NAMES) <= set(METRICS) and list(METRIC_DISPLAY) == list(METRICS)
    assert METRIC_DISPLAY["speed_m_s"] == ("speed", 100.0, "cm/s") and METRIC_DISPLAY["peak_torque_N_m"][2] == "mN m"
    assert GENE_AT_MOST["modulus"] == 1000.0 and GENE_AT_MOST["length"] == 1000.0  # GPa, cm: 1 TPa, 10 m


def test_a_typed_display_value_is_the_nearest_float_of_its_si_value():
    assert GENES["length_m"].si(7.0) == 0.07 and GENES["modulus_Pa"].si(1.94) == 1.94e9
    assert METRICS["power_W"].si(2.66) == 2.66e-3 and METRICS["speed_m_s"].si(5.7) == 0.057
    assert METRICS["efficiency"].column == "efficiency_pct" and METRICS["speed_m_s"].si_unit == "m/s"
