"""Hostile inputs to `fin-designer calibrate` beyond the malformed files of test_calibration.py."""

import re

import pytest

from fin_designer.calibration.run import calibrate_file
from fin_designer.errors import CalibrationError

HEADER = "specimen,t_inner_mm,replicate,length_mm,width_mm,thickness_mm,displacement_mm,load_N"


def _rows(thickness="1.2", load_scale=1.0, t=(0.3, 0.6, 0.9), specimens_per_t=1):
    rows = [HEADER]
    for k, ti in enumerate(t):
        for s in range(specimens_per_t):
            for r in range(3):
                for i in range(1, 6):
                    kk = 0.5 + 12.0 * (ti / 1.2) ** 3
                    load = (kk * i * 1.5e-3 + 1e-4 * (1 + 0.01 * r)) * load_scale
                    rows.append(f"S{k}_{s},{ti},{r + 1},100,20,{thickness},{i * 1.5},{load!r}")
    return "\n".join(rows) + "\n"


def _one_line(err, pattern):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]


@pytest.mark.parametrize("thickness", ["2.4", "12"])
def test_specimens_thicker_than_the_fin_are_refused(in_tmp_root, run_cli, thickness):
    (in_tmp_root / "thick.csv").write_text(_rows(thickness))
    before = (in_tmp_root / "calibration" / "calibration.toml").read_bytes()
    code, out, err = run_cli("calibrate", "thick.csv")
    assert code != 0
    _one_line(err, rf"the specimens average {float(thickness):.3f} mm thick but the robot's fin \(robot-14cm\) is "
                   r"1.200 mm; .*check the thickness column")
    assert (in_tmp_root / "calibration" / "calibration.toml").read_bytes() == before  # not overwritten


def test_a_robot_with_that_fin_accepts_them(in_tmp_root, run_cli):
    from fin_designer.fileio import write_toml
    from fin_designer.robot import RobotProfile, robot_to_toml_dict

    d = robot_to_toml_dict(RobotProfile())
    d["fin"]["thickness_m"] = 2.4e-3
    write_toml(in_tmp_root / "thick-robot.toml", d)
    (in_tmp_root / "thick.csv").write_text(_rows("2.4"))
    code, out, err = run_cli("calibrate", "thick.csv", "--robot", "thick-robot.toml", "--out", "thick.toml")
    assert code == 0, err
    import tomllib

    assert tomllib.loads((in_tmp_root / "thick.toml").read_text())["total_thickness_m"] == pytest.approx(2.4e-3)


def test_slightly_off_thickness_warns(tmp_path):
    p = tmp_path / "l.csv"
    p.write_text(_rows("1.24"))  # 3.3 % thick: accepted, but said
    res = calibrate_file(p, write=False)
    assert any("1.240 mm thick, 3.3% off the robot's 1.200 mm fin" in w for w in res.warnings), res.warnings


def test_optimize_refuses_a_calibration_for_another_laminate(in_tmp_root, run_cli):
    from fin_designer.fileio import write_toml
    from fin_designer.robot import RobotProfile, robot_to_toml_dict

    d = robot_to_toml_dict(RobotProfile())
    d["fin"]["thickness_m"] = 2.4e-3
    write_toml(in_tmp_root / "thick-robot.toml", d)
    (in_tmp_root / "thick.csv").write_text(_rows("2.4"))
    assert run_cli("calibrate", "thick.csv", "--robot", "thick-robot.toml", "--out", "thick.toml")[0] == 0
    code, out, err = run_cli("optimize", "--out", "s", "--calibration", "thick.toml", "--population", "4",
                             "--generations", "1", "--replicates", "1", "--workers", "1",
                             "--evaluator", "fin_designer.optimize.testproblems:zdt1")
    assert code != 0
    _one_line(err, r"thick.toml is for a 2.400 mm laminate but the robot's fin is 1.200 mm thick")
    assert not (in_tmp_root / "s").exists()


def test_loads_in_a_wrong_unit_are_one_line(in_tmp_root, run_cli):
    (in_tmp_root / "tiny.csv").write_text(_rows(load_scale=1e-300))
    code, out, err = run_cli("calibrate", "tiny.csv", "--out", "out.toml")
    assert code != 0
    _one_line(err, r"tiny.csv, row 2: specimen 'S0_0' replicate '1' gives E = .* Pa, not a material's modulus")
    assert not (in_tmp_root / "out.toml").exists()


def test_rerun_on_the_same_inputs_is_byte_identical(in_tmp_root, run_cli):
    target = in_tmp_root / "calibration" / "calibration.toml"
    before = target.read_bytes()
    stat = target.stat()
    code, out, err = run_cli("calibrate", "data/loadcell.csv")
    assert code == 0, err
    assert f"kept {target} (unchanged)" in out or "kept calibration" in out
    assert target.read_bytes() == before
    assert target.stat().st_mtime_ns == stat.st_mtime_ns  # not even rewritten


def test_changed_inputs_are_written_with_todays_date(in_tmp_root, run_cli):
    import datetime
    import tomllib

    target = in_tmp_root / "calibration" / "calibration.toml"
    before = target.read_bytes()
    (in_tmp_root / "other.csv").write_text(_rows())
    # another file never silently becomes the active calibration (issue 30): --out, or --force
    code, out, err = run_cli("calibrate", "other.csv")
    assert code == 1 and target.read_bytes() == before
    assert "active calibration" in err and "--out FILE" in err and "--force" in err
    code, out, err = run_cli("calibrate", "other.csv", "--force")
    assert code == 0, err
    assert target.read_bytes() != before and "wrote " in out
    assert tomllib.loads(target.read_text())["created"] == datetime.date.today().isoformat()


def test_held_out_error_cost_grows_with_thicknesses_not_specimens(tmp_path, monkeypatch):
    """The held-out error refits once per interior core thickness, however many specimens share it
    (it used to refit once per specimen, each refit over all of them: quadratic)."""
    from fin_designer.calibration.curves import ModulusCurves

    calls = {"n": 0}
    real = ModulusCurves.fit_params

    def counting(self, kind, specimens):
        calls["n"] += 1
        return real(self, kind, specimens)

    monkeypatch.setattr(ModulusCurves, "fit_params", counting)
    p = tmp_path / "many.csv"
    p.write_text(_rows(t=(0.3, 0.45, 0.6, 0.75, 0.9), specimens_per_t=40))
    res = calibrate_file(p, write=False)
    n_kinds = len(res.candidates)
    assert len(res.calibration.specimens) == 200
    assert calls["n"] <= n_kinds * (1 + 3)  # one fit + one per interior thickness, per model


def test_held_out_error_is_leave_one_out_for_distinct_thicknesses(tmp_path):
    """With one specimen per thickness the grouped hold-out is exactly the textbook leave-one-out."""
    import numpy as np

    from fin_designer.calibration.curves import ModulusCurves

    p = tmp_path / "five.csv"
    p.write_text(_rows(t=(0.3, 0.45, 0.6, 0.75, 0.9)))
    res = calibrate_file(p, write=False)
    specs = res.calibration.specimens
    curves = ModulusCurves(res.calibration.total_thickness_m)
    for kind, cand in res.candidates.items():
        if cand.error:
            continue
        errs = []
        for i in range(1, len(specs) - 1):
            rest = [s for j, s in enumerate(specs) if j != i]
            pred = float(curves.predict(kind, curves.fit_params(kind, rest), specs[i].t_inner_m))
            errs.append((pred - specs[i].E_Pa) / specs[i].E_Pa)
        assert cand.quality["loo_relative_rmse"] == pytest.approx(float(np.sqrt(np.mean(np.square(errs)))), rel=1e-12)


def test_not_utf8_loadcell_is_one_line(in_tmp_root, run_cli):
    (in_tmp_root / "l1.csv").write_bytes(("# caf\xe9\n" + _rows()).encode("latin-1"))
    code, out, err = run_cli("calibrate", "l1.csv", "--out", "o.toml")
    assert code != 0
    _one_line(err, r"l1.csv: the load-cell CSV is not UTF-8")


def test_out_onto_a_directory_or_under_a_file_is_one_line(in_tmp_root, run_cli):
    (in_tmp_root / "d").mkdir()
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--out", "d")
    assert code != 0
    _one_line(err, r"cannot write d: it is a directory; give a file name")
    (in_tmp_root / "f").write_text("x")
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--out", "f/cal.toml")
    assert code != 0
    _one_line(err, r"cannot write f/cal.toml: f is a file, not a directory")
