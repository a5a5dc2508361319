"""`fin-designer calibrate`: truth recovery from synthetic data, CLI output, the shipped file, bad input."""

import json
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from fin_designer.calibration import load_calibration
from fin_designer.calibration.loadcell import read_loadcell
from fin_designer.calibration.run import calibrate_file
from fin_designer.calibration.synthetic import SyntheticSpec, generate
from fin_designer.errors import CalibrationError, DataFileError
from fin_designer.fileio import first_difference

from tolerance import assert_same_table

QUIET = dict(interface_m=0.0, replicate_cv=0.0, load_sd_N=1e-7, load_rel_sd=1e-4, dims_sd_m=(0.0, 0.0, 0.0))
HEADER = "specimen,t_inner_mm,replicate,length_mm,width_mm,thickness_mm,displacement_mm,load_N"


def _write(tmp_path, text, name="l.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def example():
    return generate(replace(SyntheticSpec(), interface_m=0.0))


def test_recovers_known_moduli_quiet(tmp_path):
    text, truth = generate(replace(SyntheticSpec(), **QUIET))
    res = calibrate_file(_write(tmp_path, text), write=False)
    for fit, true in zip(res.replicates, truth):
        assert (fit.specimen, fit.replicate) == (true["specimen"], true["replicate"])
        assert fit.modulus_Pa == pytest.approx(true["E_Pa"], rel=2e-3)
        assert fit.n_points == 5 and fit.r2 > 0.9999
    assert res.calibration.kind == "three-layer"
    assert res.calibration.params["E_core_Pa"] == pytest.approx(2.5e9, rel=1e-3)
    assert res.calibration.params["E_skin_Pa"] == pytest.approx(1.0e6, rel=0.05)


def test_recovers_known_moduli_with_realistic_noise(tmp_path, example):
    text, truth = example
    res = calibrate_file(_write(tmp_path, text), write=False)
    for fit, true in zip(res.replicates, truth):
        assert fit.modulus_Pa == pytest.approx(true["E_Pa"], rel=0.05)
    assert res.calibration.params["E_core_Pa"] == pytest.approx(2.5e9, rel=0.05)
    # E_skin is barely identifiable from cores >= 0.3 mm (it is ~2 % of E there): only bound it
    assert 0 <= res.calibration.params["E_skin_Pa"] < 20e6
    means = {s.specimen: s.E_Pa for s in res.calibration.specimens}
    for true in truth:
        assert means[true["specimen"]] == pytest.approx(true["specimen_E_Pa"], rel=0.08)


def test_cli_json_keys_and_written_file(in_tmp_root, run_cli):
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--json", "--out", "cal.toml", "--plot", "fig6.png")
    assert code == 0, err
    data = json.loads(out)
    assert {"specimens", "model", "printable_range_Pa", "warnings", "written"} <= set(data)
    assert set(data["specimens"][0]) >= {"specimen", "t_inner_m", "E_Pa", "E_std_Pa", "replicates", "r2_min"}
    assert set(data["model"]) >= {"kind", "E_skin_Pa", "E_core_Pa", "total_thickness_m", "rmse_Pa"}
    cal = load_calibration(in_tmp_root / "cal.toml")
    assert data["printable_range_Pa"] == pytest.approx(list(cal.printable_range_Pa))
    assert (in_tmp_root / "fig6.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    raw = tomllib.loads((in_tmp_root / "cal.toml").read_text())
    assert raw["source"]["path"] == "data/loadcell.csv" and len(raw["source"]["sha256"]) == 64
    assert raw["layer_pitch_m"] == pytest.approx(30e-6) and len(raw["specimens"]) == 6


def test_cli_text_summary_and_pitch(in_tmp_root, run_cli):
    code, out, _ = run_cli("calibrate", "data/loadcell.csv", "--pitch", "16", "--out", "c16.toml")
    assert code == 0 and "printable" in out and "E_GPa" in out
    assert load_calibration(in_tmp_root / "c16.toml").layer_pitch_m == pytest.approx(16e-6)


def test_shipped_calibration_is_what_the_command_produces(in_tmp_root, run_cli):
    """The shipped file against a fresh fit, written elsewhere (a rerun onto the shipped file would
    keep it): every float within 1e-9 relative (the fit's last digits depend on the machine's BLAS
    and libm), every string, integer and flag exactly."""
    shipped = tomllib.loads((in_tmp_root / "calibration" / "calibration.toml").read_text())
    code, _, err = run_cli("calibrate", "data/loadcell.csv", "--out", "fresh.toml")
    assert code == 0, err
    fresh = tomllib.loads((in_tmp_root / "fresh.toml").read_text())
    shipped.pop("created"), fresh.pop("created")
    assert first_difference(shipped, fresh, rel_tol=1e-9) is None
    assert fresh["allowed_core_layers"] == shipped["allowed_core_layers"] == list(range(10, 35))
    assert fresh["params"]["E_core_Pa"] == pytest.approx(shipped["params"]["E_core_Pa"], rel=1e-9)
    assert load_calibration().source_sha256 == shipped["source"]["sha256"]


def _perturbed(text: str, rel: float) -> str:
    """The calibration file ``text`` as another machine might write it: every float times (1 + rel),
    the header and layout fin-designer writes."""
    import tomli_w

    def scale(v):
        if isinstance(v, dict):
            return {k: scale(x) for k, x in v.items()}
        if isinstance(v, list):
            return [scale(x) for x in v]
        return v * (1 + rel) if type(v) is float else v

    comments = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
    return comments + tomli_w.dumps(scale(tomllib.loads(text)))


@pytest.mark.parametrize("rel, kept", [(1e-15, True), (-3e-16, True), (1e-6, False)])
def test_a_file_whose_floats_differ_in_the_last_digits_is_kept_byte_for_byte(in_tmp_root, run_cli, rel, kept):
    """Another machine's fit of the same inputs differs in the last digits (1e-16 to 1e-13): the
    file is kept as it is. A value 1e-6 off is another calibration: rewritten."""
    target = in_tmp_root / "calibration" / "calibration.toml"
    text = _perturbed(target.read_text(), rel)
    assert text != target.read_text() and text.count("\n") == target.read_text().count("\n")
    target.write_text(text)
    stat = target.stat()
    code, out, err = run_cli("calibrate", "data/loadcell.csv")
    assert code == 0, err
    if kept:
        assert f"kept {target} (unchanged)" in out
        assert target.read_text() == text and target.stat().st_mtime_ns == stat.st_mtime_ns  # not even rewritten
    else:
        assert f"wrote {target}" in out and target.read_text() != text
        assert first_difference(tomllib.loads(target.read_text()), tomllib.loads(text)) is not None


def test_the_other_machines_calibration_of_issue_30_is_kept(in_tmp_root, run_cli):
    """The floats an AMD EPYC machine's `calibrate` gave (issue 30), and round-off residuals of the
    interpolating candidate at other round-off: the shipped file stays as it is."""
    target = in_tmp_root / "calibration" / "calibration.toml"
    text = target.read_text()
    other = {"rmse_Pa = 13404659.691118965": "rmse_Pa = 13404659.691118902",
             "    1445445512.5458062,": "    1445445512.5458064,",
             "rmse_Pa = 1.7589262336120778e-07": "rmse_Pa = 3.1e-07",
             "relative_rmse = 2.451560107643633e-16": "relative_rmse = 4.9e-16"}
    for a, b in other.items():
        assert a in text
        text = text.replace(a, b)
    target.write_text(text)
    code, out, err = run_cli("calibrate", "data/loadcell.csv")
    assert code == 0, err
    assert f"kept {target} (unchanged)" in out and target.read_text() == text


@pytest.mark.parametrize("edit", ["sha256", "layers", "comment", "model"])
def test_a_file_with_another_string_integer_or_a_hand_edit_is_rewritten(in_tmp_root, run_cli, edit):
    """Only floats get a tolerance: another source hash, another core layer count, another model
    name, or a file edited by hand (not as fin-designer writes it) is rewritten."""
    target = in_tmp_root / "calibration" / "calibration.toml"
    text = target.read_text()
    changed = {"sha256": lambda t: t.replace('sha256 = "04e9', 'sha256 = "14e9', 1),
               "layers": lambda t: t.replace("    34,\n]", "    35,\n]", 1),
               "comment": lambda t: t.replace("# re-run the command", "# rerun the command", 1),
               "model": lambda t: t.replace('chosen = "three-layer"', 'chosen = "three_layer"', 1)}[edit](text)
    assert changed != text
    target.write_text(changed)
    code, out, err = run_cli("calibrate", "data/loadcell.csv")
    assert code == 0, err
    assert f"wrote {target}" in out
    assert tomllib.loads(target.read_text())["source"]["sha256"].startswith("04e9")
    assert target.read_text().count("    34,\n]") == 1 and "# re-run the command" in target.read_text()


def test_shipped_example_is_labelled_synthetic_and_reproducible(in_tmp_root):
    text = (in_tmp_root / "data" / "loadcell.csv").read_text()
    assert text.startswith("# SYNTHETIC")
    assert_same_table(generate(SyntheticSpec())[0], text)  # each number to its last printed digit


def test_known_units_are_converted(tmp_path, example):
    text, _ = example
    lines = text.splitlines()
    base = calibrate_file(_write(tmp_path, text), write=False).replicates
    hdr = [i for i, l in enumerate(lines) if l.startswith("specimen,")][0]
    lines[hdr] = lines[hdr].replace("load_N", "load_mN").replace("length_mm", "length_cm")
    for i in range(hdr + 1, len(lines)):
        c = lines[i].split(",")
        c[3] = repr(float(c[3]) / 10)
        c[7] = repr(float(c[7]) * 1e3)
        lines[i] = ",".join(c)
    conv = calibrate_file(_write(tmp_path, "\n".join(lines), "u.csv"), write=False).replicates
    assert [r.modulus_Pa for r in conv] == pytest.approx([r.modulus_Pa for r in base], rel=1e-9)


def _rows(n_spec=2, t=(0.3, 0.9), bad=None):
    rows = [HEADER]
    for s in range(n_spec):
        for r in range(3):
            for i in range(1, 6):
                k = 0.5 if t[s] < 0.5 else 12.0
                rows.append(f"S{s + 1},{t[s]},{r + 1},100,20,1.2,{i * 1.5},{k * i * 1.5e-3 + 1e-4:.7f}")
    if bad:
        bad(rows)
    return "\n".join(rows) + "\n"


def _set(row, col, value):
    """Edit field ``col`` of ``rows[row]`` (file line row + 1)."""

    def edit(rows):
        c = rows[row].split(",")
        c[col] = value
        rows[row] = ",".join(c)
    return edit


BAD = {
    "misspelt column": (HEADER.replace("length_mm", "lenght_mm") + "\nS1,0.3,1,100,20,1.2,1,0.1\n",
                        r"row 1, column 'lenght_mm': unknown column 'lenght_mm'; did you mean 'length_mm'\?"),
    "missing column": (HEADER.replace(",load_N", "") + "\nS1,0.3,1,100,20,1.2,1\n", r"missing column 'load_N'"),
    "unknown unit": (HEADER.replace("load_N", "load_kips") + "\nS1,0.3,1,100,20,1.2,1,0.1\n",
                     r"column 'load_kips': unit 'kips' .* use 'load_N'"),
    "no unit": (HEADER.replace("width_mm", "width") + "\nS1,0.3,1,100,20,1.2,1,0.1\n", r"has no unit; name it 'width_mm'"),
    "empty file": ("# only a comment\n", r"no header and no data"),
    "header only": (HEADER + "\n", r"no data rows"),
    "non-numeric": (_rows(bad=_set(3, 7, "abc")), r"row 4, column 'load_N': 'abc' is not a number"),
    "NaN": (_rows(bad=_set(4, 6, "nan")), r"row 5, column 'displacement_mm': 'nan' is not a finite number"),
    "zero width": (_rows(bad=_set(2, 4, "0")), r"row 3, column 'width_mm': width must be > 0"),
    "negative length": (_rows(bad=_set(2, 3, "-100")), r"row 3, column 'length_mm': length must be > 0"),
    "non-increasing load": (_rows(bad=_set(4, 7, "0.0001")), r"row 5, column 'load_N': load does not increase"),
    "one point": (_rows(bad=lambda rows: rows.append("S9,0.6,1,100,20,1.2,1,0.01")),
                  r"replicate '1' of specimen 'S9' has 1 point; a stiffness fit needs >= 2"),
    "wrong field count": (_rows(bad=lambda rows: rows.insert(2, "S1,0.3,1,100")), r"row 3: 4 fields"),
    "one t_inner only": (_rows(n_spec=2, t=(0.3, 0.3)), r"all specimens have t_inner 0.3 mm"),
    "one specimen": (_rows(n_spec=1), r"all specimens have t_inner 0.3 mm"),
    "t_inner changes": (_rows(bad=_set(3, 1, "0.31")), r"row 4, column 't_inner_mm': specimen 'S1' has t_inner"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_one_line_no_output(in_tmp_root, run_cli, case):
    text, pattern = BAD[case]
    _write(in_tmp_root, text, "bad.csv")
    code, out, err = run_cli("calibrate", "bad.csv", "--out", "out.toml", "--plot", "fig.png")
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err
    import re
    assert re.search(pattern, lines[0]), lines[0]
    assert not (in_tmp_root / "out.toml").exists() and not (in_tmp_root / "fig.png").exists()
    assert not list(in_tmp_root.glob(".out.toml*"))


def test_errors_are_the_documented_types(tmp_path):
    with pytest.raises(DataFileError) as info:
        read_loadcell(_write(tmp_path, BAD["non-numeric"][0]))
    assert info.value.row == 4 and info.value.column == "load_N"
    with pytest.raises(CalibrationError):
        calibrate_file(_write(tmp_path, BAD["one specimen"][0], "one.csv"), write=False)


def test_inconsistent_replicates_warn_but_fit(tmp_path):
    def soften(rows):  # replicate 3 of S2 three times stiffer
        for i, line in enumerate(rows):
            c = line.split(",")
            if c[0] == "S2" and c[2] == "3":
                c[7] = f"{float(c[7]) * 3:.7f}"
                rows[i] = ",".join(c)
    res = calibrate_file(_write(tmp_path, _rows(n_spec=2, bad=soften)), write=False)
    assert any("specimen 'S2': replicates disagree" in w for w in res.warnings)
    assert res.calibration.kind == "three-layer"


def test_large_deflection_warns(tmp_path):
    res = calibrate_file(_write(tmp_path, _rows(bad=_set(5, 6, "12"))), write=False)
    assert any(w.startswith("specimen 'S1' replicate '1'") and "> 0.1 L" in w for w in res.warnings)


def test_requested_models_and_unfittable_model(in_tmp_root, run_cli):
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--model", "monotone", "--out", "m.toml", "--json")
    assert code == 0, err
    cal = load_calibration(in_tmp_root / "m.toml")
    assert cal.kind == "monotone"
    means = np.array([s.E_Pa for s in cal.specimens])
    assert cal.modulus_at(np.array([s.t_inner_m for s in cal.specimens])) == pytest.approx(means, rel=1e-9)
    # the cubic example data make a straight line negative at 0.3 mm: refused, nothing written
    code, _, err = run_cli("calibrate", "data/loadcell.csv", "--model", "linear", "--out", "l.toml")
    assert code != 0 and "--model linear cannot be fitted" in err and not (in_tmp_root / "l.toml").exists()


def test_linear_model_on_linear_data(tmp_path):
    res = calibrate_file(_write(tmp_path, _rows(n_spec=2)), model="linear", write=False)
    cal = res.calibration
    lo, hi = cal.printable_range_Pa
    assert cal.kind == "linear" and cal.modulus_at(cal.thickness_for((lo + hi) / 2)) == pytest.approx((lo + hi) / 2)


def test_bad_plot_extension_writes_nothing(in_tmp_root, run_cli):
    code, _, err = run_cli("calibrate", "data/loadcell.csv", "--out", "x.toml", "--plot", "fig.bmp")
    assert code != 0 and "--plot file must end in" in err and not (in_tmp_root / "x.toml").exists()


def test_auto_switches_model_only_when_clearly_better(tmp_path):
    # E proportional to t_inner (not cubic): line and monotone curve predict held-out specimens far better
    rows = [HEADER]
    for s, t in enumerate((0.3, 0.45, 0.6, 0.75, 0.9)):
        for r in range(3):
            for i in range(1, 6):
                rows.append(f"S{s + 1},{t},{r + 1},100,20,1.2,{i * 1.5},{20 * t * i * 1.5e-3 * (1 + 0.01 * r):.7f}")
    res = calibrate_file(_write(tmp_path, "\n".join(rows) + "\n"), write=False)
    kind = res.calibration.kind
    assert kind in ("linear", "monotone") and "clearly better" in res.reason
    loo = {k: f.quality["loo_relative_rmse"] for k, f in res.candidates.items()}
    assert loo[kind] == min(loo.values()) and loo[kind] < 0.7 * loo["three-layer"]
