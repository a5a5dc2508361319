"""`fin-designer compare` and `report --compare`: two studies' fronts side by side, the numbers
checked against an independent sweep of front.csv."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from fin_designer.optimize.front import write_front_outputs
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.testproblems import zdt1

CORES = tuple((n, 0.1e9 * (1.2 ** (n - 14)), 0.035 - 0.0002 * n) for n in range(14, 25))
SMALL = dict(population=16, generations=5, replicates=2, seed=9, progress=False, cores=CORES, workers=1,
             evaluate=zdt1)


def sweep_hypervolume(speed, eff) -> float:
    """Area dominated by (speed, efficiency) points, both maximised, above (0, 0): a staircase sum."""
    pts = sorted(zip(speed, eff), key=lambda p: -p[0])
    area, best_eff = 0.0, 0.0
    for v, e in pts:
        if e > best_eff:
            area += v * (e - best_eff)
            best_eff = e
    return area


def front_columns(study):
    with open(study / "front.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return np.array([float(r["speed_m_s"]) for r in rows]), np.array([float(r["efficiency"]) for r in rows])


@pytest.fixture
def two_studies(in_tmp_root):
    uni, gra = in_tmp_root / "uniform", in_tmp_root / "graded"
    run_study(uni, **SMALL)
    run_study(gra, stiffness="graded", **SMALL)
    for d in (uni, gra):
        write_front_outputs(d)
    return uni, gra


def test_compare_numbers_are_those_of_the_fronts(two_studies, run_cli, tmp_path):
    import json

    uni, gra = two_studies
    code, out, err = run_cli("compare", uni, gra, "--min-speed", "100", "--json")
    assert code == 0, err
    got = json.loads(out)
    for study, summary in zip((uni, gra), got["studies"]):
        v, e = front_columns(study)
        assert summary["hypervolume_m_s"] == pytest.approx(sweep_hypervolume(v, e), rel=1e-12)
        assert summary["top_speed_m_s"] == v.max()
        fast = v >= 1.0
        assert summary["best_efficiency_above_min_speed"] == (e[fast].max() if fast.any() else None)
    assert [s["stiffness"] for s in got["studies"]] == ["uniform", "graded"]
    assert got["studies"][1]["gradient"]["segments"] == 5
    assert got["hypervolume_ratio"] == pytest.approx(got["studies"][1]["hypervolume_m_s"]
                                                     / got["studies"][0]["hypervolume_m_s"])
    fig = tmp_path / "cmp.png"
    code, out, err = run_cli("compare", uni, gra, "--figure", fig)
    assert code == 0 and fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "hypervolume" in out
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"a user's picture")
    code, out, err = run_cli("compare", uni, gra, "--figure", mine)
    assert code != 0 and mine.read_bytes() == b"a user's picture" and len(err.strip().splitlines()) == 1


def test_report_has_the_comparison_section(two_studies, run_cli, tmp_path):
    uni, gra = two_studies
    out_html = tmp_path / "r.html"
    code, out, err = run_cli("report", gra, "--out", out_html, "--compare", uni, "--no-calibration")
    assert code == 0, err
    html = out_html.read_text()
    assert "Uniform and graded cores" in html and 'id="fig-compare"' in html
    assert '"segment_modulus_GPa":[[' in html  # the graded cards list every segment's modulus
    assert "E tip (GPa)" in html and "E root (GPa)" in html  # Fig. 10 of a graded front
    v, e = front_columns(gra)
    assert f"{sweep_hypervolume(v, e) * 1e3:.4f}" in html


def test_a_planform_comparison_names_the_planform_in_compare_and_the_report(run_cli, tmp_path):
    """The shipped rectangle and taper studies: `compare` says stiffness and planform apart (a taper
    study once read as stiffness 'taper'), and `report --compare` labels and summarises the planform."""
    from pathlib import Path

    studies = Path(__file__).resolve().parents[1] / "studies"
    code, out, err = run_cli("compare", studies / "paper", studies / "taper", "--json")
    assert code == 0, err
    a, b = json.loads(out)["studies"]
    assert (a["stiffness"], a["planform_kind"], b["stiffness"], b["planform_kind"]) == \
        ("uniform", "rectangle", "uniform", "taper")
    assert 0 < b["planform"]["share_expanding"] < 1
    out_html = tmp_path / "r.html"
    code, out, err = run_cli("report", studies / "taper", "--out", out_html, "--compare", studies / "paper")
    assert code == 0, err
    html = out_html.read_text()
    assert "uniform, taper (" in html and "planform of the uniform, taper front" in html
