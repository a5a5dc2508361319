"""``simulate --designs`` on a study's own front.csv (SI columns, a planform's or a graded core's
segments 2..N): each row swims at its own per-segment genes and gives the objectives the study
stored; a table missing one of those columns is refused in one line naming it
(fin_designer/design_table.py, fin_designer.genome.Layout.of_names)."""

import csv
import re

import numpy as np
import pytest

from fin_designer.genome import DISPLAY_UNITS, HEIGHT, Layout

OBJECTIVES = ("speed_m_s", "efficiency", "power_W")


@pytest.fixture(scope="module")
def taper_front(tmp_path_factory):
    """front.csv of a tiny ``--planform taper`` study (one generation of eight)."""
    from fin_designer.cli import main

    study = tmp_path_factory.mktemp("taper") / "t"
    assert main(["optimize", "--out", str(study), "--planform", "taper", "--population", "8", "--generations", "1",
                 "--replicates", "1", "--seed", "3", "--workers", "1"]) == 0
    assert main(["front", str(study), "--no-figures"]) == 0
    return study / "front.csv"


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=header, lineterminator="\n", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _display(rows, layout):
    """The front's rows with their genes in the display columns (cm, GPa) instead of SI."""
    return [{d: repr(DISPLAY_UNITS[layout.base_of(n)].show(float(r[n])))
             for n, d in zip(layout.names, layout.columns(display=True))} for r in rows]


def test_a_taper_front_simulates_to_its_stored_objectives(taper_front, tmp_path, run_cli):
    front = _rows(taper_front)
    layout = Layout.of_names(front[0])
    assert layout.varies(HEIGHT) and "height_5_m" in front[0]
    assert any(r["height_5_m"] != r["height_m"] for r in front)  # the rows do taper
    display = _display(front, layout)
    _write(tmp_path / "display.csv", list(display[0]), display)
    for name in (taper_front, tmp_path / "display.csv"):  # front.csv's SI columns, or cm and GPa
        code, out, err = run_cli("simulate", "--designs", name, "--out", tmp_path / "out.csv")
        assert code == 0, err
        got = _rows(tmp_path / "out.csv")
        assert len(got) == len(front) and all(r["valid"] == "true" for r in got)
        for key in OBJECTIVES:
            np.testing.assert_allclose([float(r[key]) for r in got], [float(r[key]) for r in front], rtol=1e-9)
    # a rectangle of the root's height swims differently: the heights reach the simulator
    flat = [{**r, **{c: r["height_m"] for c in HEIGHT.names(5)}} for r in front]
    _write(tmp_path / "flat.csv", list(front[0]), flat)
    assert run_cli("simulate", "--designs", tmp_path / "flat.csv", "--out", tmp_path / "out.csv")[0] == 0
    assert [r["speed_m_s"] for r in _rows(tmp_path / "out.csv")] != [r["speed_m_s"] for r in front]


@pytest.mark.parametrize("source, drop", [("taper", "height_4_m"), ("taper", "height_4_cm"),
                                          ("graded", "damping_ratio_3"), ("graded", "modulus_5_GPa")])
def test_an_incomplete_planform_or_graded_table_is_refused_naming_the_column(taper_front, in_tmp_root, run_cli,
                                                                             source, drop):
    front = _rows(taper_front if source == "taper" else in_tmp_root / "studies/graded/front.csv")[:2]
    layout = Layout.of_names(front[0])
    if drop.endswith(("_cm", "_GPa")):
        front = _display(front, layout)
    header = [c for c in front[0] if c != drop]
    _write(in_tmp_root / "in.csv", header, front)
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--out", "out.csv")
    lines = err.strip().splitlines()
    assert code != 0 and len(lines) == 1 and "Traceback" not in err, err
    assert re.search(rf"row 1: missing column\(s\) {drop} of a fin of 5 segments .*; the header must name", lines[0])
    assert not (in_tmp_root / "out.csv").exists()
