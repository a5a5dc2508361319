"""The schema layer (fin_designer/schema.py), over every file type it reads: robot and mount
profiles, printer and material files, the calibration, solutions, a study's front.csv. For each: an unknown key and an unknown section
are refused with a did-you-mean, types are strict (no bool for a number, no text for a number, no
text for a table), and a number outside its declared plausible range is refused, naming its unit."""

from __future__ import annotations

import re

import pytest

SIX = ("--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1", "--modulus", "0.5",
       "--damping", "0.03")
EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step", "--out", "ex")

# file type -> (shipped file, argv reading the edited copy {F}, (section, key) of a number, a section name,
#               an implausible value and its unit)
FILES = {
    "robot profile": ("profiles/robot-14cm.toml", ("simulate", "--robot", "{F}", *SIX),
                      ("body", "drag_coefficient"), "servo", "1e6", ""),
    "mount profile": ("profiles/mount-servo-horn.toml", (*EXPORT, "--mount", "{F}"),
                      ("holes", "diameter_m"), "holes", "3.0", "m"),
    "printer": ("materials/connex350.toml", (*EXPORT, "--printer", "{F}", "--allow-other-printer"),
                (None, "dimension_step_m"), "sources", "0.02", "m"),
    "material": ("materials/VeroWhitePlus.toml", (*EXPORT,), (None, "density_kg_m3"), "sources", "1e9", "kg/m^3"),
    "calibration": ("calibration/calibration.toml", (*EXPORT, "--calibration", "{F}"),
                    (None, "layer_pitch_m"), "source", "0.5", "m"),
    "solutions": ("studies/paper/solutions.toml", ("simulate", "--solution", "Fin1", "--solutions", "{F}"),
                  ("solutions", "amplitude_rad"), "solutions.predicted", "400.0", ""),
}


def _set(text: str, section, key: str, value: str) -> str:
    """Replace the first ``key = ...`` after ``[section]`` (or at the top) with ``key = value``."""
    start = 0 if section is None else re.search(rf"^\[+{re.escape(section)}\]+\s*$", text, re.M).end()
    m = re.compile(rf"^{re.escape(key)} = .*$", re.M).search(text, start)
    return text[:m.start()] + f"{key} = {value}" + text[m.end():]


def _rename(text: str, section, key: str, new: str) -> str:
    start = 0 if section is None else re.search(rf"^\[+{re.escape(section)}\]+\s*$", text, re.M).end()
    m = re.compile(rf"^{re.escape(key)} = ", re.M).search(text, start)
    return text[:m.start()] + f"{new} = " + text[m.end():]


def _misspell(name: str) -> str:
    return name[:2] + name[3:]  # drag_coefficient -> drg_coefficient


def _section_misspelt(text: str, section: str) -> str:
    m = re.search(rf"^\[+{re.escape(section)}\]+", text, re.M)  # the table itself, not a comment naming it
    last = section.split(".")[-1]
    return text[:m.start()] + m.group(0).replace(last, last + "s") + text[m.end():]


CASES = {
    "unknown key": (lambda t, s, k, sec, v: _rename(t, s, k, _misspell(k)),
                    lambda s, k, sec, u: rf"unknown key {_misspell(k)}\b.*; did you mean '{k}'\?"),
    "unknown section": (lambda t, s, k, sec, v: _section_misspelt(t, sec),
                        lambda s, k, sec, u: rf"unknown section \[.*{sec.split('.')[-1]}s\]; did you mean \[.*\]\?"),
    "bool for a number": (lambda t, s, k, sec, v: _set(t, s, k, "true"),
                          lambda s, k, sec, u: rf"{k} must be a number, got True"),
    "text for a number": (lambda t, s, k, sec, v: _set(t, s, k, '"0.3"'),
                          lambda s, k, sec, u: rf"{k} must be a number, got '0.3'"),
    "implausible value": (lambda t, s, k, sec, v: _set(t, s, k, v),
                          lambda s, k, sec, u: rf"{k} must be at most \S+" + (rf" \({re.escape(u)}\)" if u else "")),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", list(FILES))
def test_every_file_type_is_read_through_its_schema(in_tmp_root, run_cli, kind, case):
    src, argv, (section, key), other, implausible, unit = FILES[kind]
    change, message = CASES[case]
    path = in_tmp_root / src
    edited = change(path.read_text(), section, key, other, implausible)
    if kind == "material":  # a printer names its materials: edit the shipped one in place
        path.write_text(edited)
        name = src
    else:
        name = "edited.toml"
        (in_tmp_root / name).write_text(edited)
    code, out, err = run_cli(*[a.replace("{F}", name) for a in argv])
    assert code == 1, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert re.search(message(section, key, other, unit), lines[0]), lines[0]


def test_text_for_a_table_is_one_line(in_tmp_root, run_cli):
    (in_tmp_root / "s.toml").write_text('schema = "fin-designer/solutions@1"\nsolutions = [1, 2]\n')
    code, _, err = run_cli("simulate", "--solution", "Fin1", "--solutions", "s.toml")
    assert code == 1 and "[solutions #1] must be a table, got 1" in err


# -- front.csv (read back by report): one declared schema of columns ---------------------------------
def _front_edit(text: str, column: str, value: str | None = None, rename: str | None = None,
                add: dict | None = None) -> str:
    """The shipped front.csv with ``column``'s first value set, the column renamed, or columns added."""
    import csv
    import io

    rows = list(csv.reader(text.splitlines()))
    j = rows[0].index(column)
    if rename is not None:
        rows[0][j] = rename
    if value is not None:
        rows[1][j] = value
    for name, cell in (add or {}).items():
        rows[0].append(name)
        for r in rows[1:]:
            r.append(cell)
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


GRADED_3 = {"modulus_2_Pa": "2e8", "modulus_3_Pa": "3e8", "damping_ratio_2": "0.04", "damping_ratio_3": "0.05",
            "core_layers_2": "12", "core_layers_3": "10"}

FRONT_CASES = {
    "unknown column": (dict(column="efficiency", rename="efficency"),
                       r"column 'efficency'.*unknown column 'efficency'; did you mean 'efficiency'\?.*note_"),
    "unknown extra column": (dict(column="id", add={"lab_W": "1"}), r"unknown column 'lab_W'; a front.csv holds only"),
    "text for a number": (dict(column="power_W", value="fast"), r"row 2, column 'power_W': 'fast' is not a number"),
    "fraction for a whole number": (dict(column="core_layers", value="16.5"),
                                    r"row 2, column 'core_layers': core_layers must be a whole number >= 1, got 16.5"),
    "flipped exponent": (dict(column="efficiency", value="5.7e182"),
                         r"row 2, column 'efficiency': efficiency must be at most 1000\S*, got 5.7e\+182"),
    "implausible gene": (dict(column="length_m", value="150"),
                         r"row 2, column 'length_m': length_m must be at most 10\S* \(m\), got 150"),
    "negative gene": (dict(column="modulus_Pa", value="-1e8"), r"modulus_Pa must be at least 0\S* \(Pa\)"),
    "a graded segment missing": (dict(column="id", add={k: v for k, v in GRADED_3.items() if k != "damping_ratio_3"}),
                                 r"missing column\(s\) damping_ratio_3 of a fin of 3 segments"),
    "a graded value implausible": (dict(column="id", add={**GRADED_3, "modulus_3_Pa": "3e18"}),
                                   r"column 'modulus_3_Pa': modulus_3_Pa must be at most \S+ \(Pa\), got 3e\+18"),
}


@pytest.mark.parametrize("case", list(FRONT_CASES))
def test_front_csv_is_read_through_its_schema(in_tmp_root, run_cli, case):
    edit, message = FRONT_CASES[case]
    study = in_tmp_root / "s"
    study.mkdir()
    (study / "front.csv").write_text(_front_edit((in_tmp_root / "studies/paper/front.csv").read_text(), **edit))
    code, out, err = run_cli("report", study, "--no-calibration")
    assert code == 1, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert re.search(message, lines[0]), lines[0]
    assert lines[0].endswith("rewrite it with `fin-designer front STUDY`") or "note_" in lines[0], lines[0]
    assert not list(study.glob("*.html"))


def test_front_csv_of_a_graded_study_reads_with_every_segment(in_tmp_root):
    from fin_designer.optimize.study_files import read_front_csv

    path = in_tmp_root / "front.csv"
    shipped = (in_tmp_root / "studies/paper/front.csv").read_text()
    path.write_text(_front_edit(shipped, "id", add=GRADED_3))
    front, names = read_front_csv(path)
    assert names[-6:] == tuple(GRADED_3) and front["modulus_3_Pa"][0] == 3e8 and front["core_layers_2"][-1] == 12
    # a graded study without printable cores has no core_layers_i
    path.write_text(_front_edit(shipped, "id", add={k: v for k, v in GRADED_3.items() if "core" not in k}))
    assert "core_layers_2" not in read_front_csv(path)[1]
