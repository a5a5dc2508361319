"""The shipped paper-scale study (studies/paper) as a lab would check it before printing: every front
design is a part the printer makes, and every named fin's prediction is that of its printed part
and survives its tolerances (issues 17 and 18)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from fin_designer.calibration import load_calibration
from fin_designer.design import FinDesign
from fin_designer.robot import load_robot
from fin_designer.optimize.solutions import load_solutions

STUDY = Path(__file__).resolve().parent.parent / "studies" / "paper"


def _front(study=STUDY):
    with open(study / "front.csv", newline="") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def _assert_predicted_and_robust(s, swum):
    """The printed part ``swum`` reproduces named fin ``s``'s prediction to 0.1 %, and the fin
    passes select's robustness rule at its tolerances."""
    for key in ("speed_m_s", "efficiency", "power_W"):
        assert getattr(swum, key) == pytest.approx(s.predicted[key], rel=1e-3), (s.name, key)
    rob = s.robustness
    assert rob["samples"] >= 100 and rob["invalid_fraction"] == 0
    assert rob["speed_m_s_p10"] >= 0.9 * s.predicted["speed_m_s"]


def test_every_front_design_is_an_allowed_core_with_its_calibrated_damping():
    cal = load_calibration()
    cores = {c.layers: c for c in cal.allowed_cores()}
    rows = _front()
    assert len(rows) > 100
    for r in rows:
        core = cores[int(r["core_layers"])]
        # the core's E, not near it: the file was written on another machine, whose libm computed the
        # cores' E (x**3) perhaps an ulp apart; 1e-12 is a few ulps, cores are percent apart
        assert float(r["modulus_Pa"]) == pytest.approx(core.modulus_achieved_Pa, rel=1e-12)
        # 1e-9 (fin_designer.fileio.VALUE_RTOL): the study ran with the calibration before its ring-down
        # fit was polished to the exact least-squares minimum; the two zeta curves are 1.4e-10 apart
        assert float(r["damping_ratio"]) == pytest.approx(float(cal.damping_ratio_at(core.t_inner_m)), rel=1e-9)


def test_each_named_fin_is_its_printed_part_and_the_export_reproduces_its_prediction(tmp_path):
    """Simulating the build sheet's printed E and damping reproduces the solutions file's
    prediction to 0.1 %, and the fin passes select's robustness rule at its tolerances."""
    import json

    from fin_designer.export import export_solution
    from fin_designer.simulate import swim

    sols = load_solutions(STUDY / "solutions.toml")
    assert sols.names() == ["Fin1", "Fin2", "Fin3", "Fin4"]
    robot = load_robot()
    for s in sols.solutions:
        rep = export_solution(s, tmp_path, step=False)
        sheet = json.loads((rep.directory / f"{s.name}-build.json").read_text())
        lay = sheet["layup"]
        assert lay["modulus_achieved_Pa"] == pytest.approx(s.design.modulus_Pa, rel=1e-12)  # computed here, written there
        assert lay["core_layers"] == s.part.core_layers
        printed = FinDesign(**{**sheet["genes"]["si"], "modulus_Pa": lay["modulus_achieved_Pa"],
                               "damping_ratio": lay["damping_ratio"]})
        _assert_predicted_and_robust(s, swim(printed, robot))
        assert sheet["robustness"] == s.robustness
    speeds = [s.predicted["speed_m_s"] for s in sols.solutions]
    assert speeds == sorted(speeds, reverse=True) and np.all(np.diff(speeds) < 0)


GRADED = STUDY.parent / "graded"


def test_every_graded_front_design_steps_through_allowed_cores_on_the_root_tip_line():
    cal = load_calibration()
    cores = {c.layers: c for c in cal.allowed_cores()}
    study_layers = sorted(n for n in cores if cores[n].modulus_achieved_Pa >= 0.1e9)
    rows = _front(GRADED)
    assert len(rows) > 100
    n = load_robot().n_segments
    for r in rows:
        layers = [int(r["core_layers"])] + [int(r[f"core_layers_{i}"]) for i in range(2, n + 1)]
        E, Z = FinDesign.from_dict({k: float(v) for k, v in r.items()
                                    if k.startswith(("amplitude", "frequency", "length", "height",
                                                     "modulus", "damping"))}).segments(n)
        for lay, e, z in zip(layers, E, Z):
            assert e == pytest.approx(cores[lay].modulus_achieved_Pa, rel=1e-12)  # each step's core (ulps apart at most)
            assert z == pytest.approx(float(cal.damping_ratio_at(cores[lay].t_inner_m)), rel=1e-9)  # as above
        k0, k1 = study_layers.index(layers[0]), study_layers.index(layers[-1])
        line = [study_layers[int(np.floor(k0 + (k1 - k0) * i / (n - 1) + 0.5))] for i in range(n)]
        assert layers == line


def test_graded_named_fins_print_as_stepped_cores_that_reproduce_their_prediction(tmp_path):
    import json

    from fin_designer.export import export_solution
    from fin_designer.simulate import swim

    sols = load_solutions(GRADED / "solutions.toml")
    assert sols.names() == ["Fin1", "Fin2", "Fin3", "Fin4"]
    robot = load_robot()
    for s in sols.solutions:
        assert s.design.graded
        rep = export_solution(s, tmp_path, step=False)
        sheet = json.loads((rep.directory / f"{s.name}-build.json").read_text())
        steps = sheet["layup"]["segments"]
        assert [st["core_layers"] for st in steps] == s.part.segment_core_layers
        printed = FinDesign.from_dict({**sheet["genes"]["si"]})
        # the genes are the solutions file's (written on another machine), the layup's E and damping
        # computed here from the calibration: E a few ulps apart at most (cores are percent apart),
        # zeta 1.4e-10 (the study's calibration before the ring-down fit was polished)
        E, Z = printed.segments(robot.n_segments)
        assert E == pytest.approx([st["modulus_achieved_Pa"] for st in steps], rel=1e-12)
        assert Z == pytest.approx([st["damping_ratio"] for st in steps], rel=1e-9)
        _assert_predicted_and_robust(s, swim(printed, robot))


def test_the_docs_quote_the_uniform_graded_comparison_as_compare_gives_it():
    from fin_designer.optimize.compare import compare_and_draw

    got = compare_and_draw(STUDY, GRADED)
    a, b = got["studies"]
    quoted = [f"{a['hypervolume_m_s'] * 1e3:.4f}", f"{b['hypervolume_m_s'] * 1e3:.4f}",
              f"{a['top_speed_m_s'] * 100:.3f} cm/s", f"{b['top_speed_m_s'] * 100:.3f} cm/s",
              f"{a['best_efficiency_above_min_speed'] * 100:.2f} %", f"{b['best_efficiency_above_min_speed'] * 100:.2f} %",
              f"{got['hypervolume_ratio']:.3f}"]
    for doc in (STUDY.parent.parent / "docs" / "study.md", GRADED / "README.md"):
        text = doc.read_text()
        for q in quoted:
            assert q in text, (doc.name, q)
    g = b["gradient"]
    assert g["share_stiffer_root"] == 1.0 and g["root_core_layers"]["median"] == 22


TAPER = STUDY.parent / "taper"


def test_taper_named_fins_print_with_their_heights_and_reproduce_their_prediction(tmp_path):
    """studies/taper's named fins: the build sheet prints each segment's height, and the printed
    part (its core's achieved E and calibrated damping, those heights) swims the prediction."""
    import json

    from fin_designer.export import export_solution
    from fin_designer.simulate import swim

    sols = load_solutions(TAPER / "solutions.toml")
    assert sols.names() == ["Fin1", "Fin2", "Fin3", "Fin4"]
    robot = load_robot()
    for s in sols.solutions:
        heights = s.design.segment_heights_m
        assert heights and len(heights) == robot.n_segments
        assert s.design.length_m >= 3 * max(heights) * (1 - 1e-9)  # the slender rule at the tallest segment
        rep = export_solution(s, tmp_path, step=False)
        sheet = json.loads((rep.directory / f"{s.name}-build.json").read_text())
        assert sheet["geometry"]["segment_heights_mm"] == pytest.approx([h * 1e3 for h in heights], abs=0.005)
        printed = FinDesign.from_dict({**sheet["genes"]["si"]})
        assert printed.segment_heights_m == pytest.approx(heights, rel=1e-12)
        _assert_predicted_and_robust(s, swim(printed, robot))


def test_the_docs_quote_the_rectangle_taper_comparison_as_compare_and_the_front_give_it():
    from fin_designer.optimize.compare import compare_and_draw

    got = compare_and_draw(STUDY, TAPER)
    knee = compare_and_draw(STUDY, TAPER, min_speed_m_s=0.057)
    a, b = got["studies"]
    assert (a["planform_kind"], b["planform_kind"]) == ("rectangle", "taper")
    quoted = [f"{a['hypervolume_m_s'] * 1e3:.4f}", f"{b['hypervolume_m_s'] * 1e3:.4f}",
              f"{a['top_speed_m_s'] * 100:.3f} cm/s", f"{b['top_speed_m_s'] * 100:.3f} cm/s",
              f"{a['best_efficiency_above_min_speed'] * 100:.2f} %", f"{b['best_efficiency_above_min_speed'] * 100:.2f} %",
              f"{got['hypervolume_ratio']:.3f}", f"{got['top_speed_ratio']:.3f}", f"{knee['best_efficiency_ratio']:.3f}",
              *(f"{s['best_efficiency_above_min_speed'] * 100:.2f} %" for s in knee["studies"])]
    rows = _front(TAPER)
    root = np.array([float(r["height_m"]) for r in rows])
    tip = np.array([float(r["height_5_m"]) for r in rows])
    shares = [f"{np.mean(np.isclose(root, tip, rtol=1e-6, atol=0)) * 100:.0f} % of the front", f"{np.mean(tip > 1.02 * root) * 100:.0f} % of the front"]
    for doc in (STUDY.parent.parent / "docs" / "study.md", TAPER / "README.md"):
        text = " ".join(doc.read_text().split())
        for q in quoted + shares:
            assert q in text, (doc.name, q)
