"""Ring-down damping calibration: record fits against known truth, dynamic modulus, the damping curve,
the Calibration damping API and its file, the shipped example, hostile input."""

import json
import math
import re
import tomllib
from dataclasses import replace

import msgspec
import numpy as np
import pytest

from fin_designer.calibration import Calibration, load_calibration, save_calibration
from fin_designer.calibration.curves import DampingCurves, core_energy_fraction
from fin_designer.calibration.model import DampingCalibration, DampingSpecimen
from fin_designer.calibration.ringdown import (
    BETA1_L,
    Record,
    dynamic_modulus_Pa,
    fit_record,
    laminate_density_kg_m3,
    natural_frequency_Hz,
    read_ringdown,
    zeta_from_decrement,
)
from fin_designer.calibration.run import calibrate_file
from fin_designer.calibration.synthetic import RingdownSpec, generate_ringdown, strain_energy_zeta
from fin_designer.errors import CalibrationError, DataFileError, OutOfRangeError
from fin_designer.fileio import first_difference

from tolerance import assert_same_table

HEADER = "specimen,t_inner_mm,replicate,length_mm,width_mm,thickness_mm,t_s,tip_displacement_mm"


def _record(zeta, f_n, *, noise=1e-5, fs=500.0, duration=None, X=5e-3, x0=1e-4, seed=0, phase_from_rest=True):
    """A synthetic first-mode free decay released from rest, with white noise (SI)."""
    rng = np.random.default_rng(seed)
    wn = 2 * np.pi * f_n
    a, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    duration = duration or min(40.0 / f_n, math.log(X / noise) / a)
    t = np.arange(int(duration * fs)) / fs
    x = X * np.exp(-a * t) * (np.cos(wd * t) + (a / wd if phase_from_rest else 0) * np.sin(wd * t))
    x += x0 + rng.normal(0, noise, t.size)
    return Record("S", "1", 0.6e-3, 0.1, 0.02, 1.2e-3, t, x, tuple(range(2, t.size + 2)), "mem.csv")


@pytest.mark.parametrize("zeta,f_n", [(0.005, 20.0), (0.02, 5.0), (0.03, 23.0), (0.08, 10.0), (0.15, 8.0)])
def test_fit_recovers_known_damping_and_frequency(zeta, f_n):
    for seed in range(3):
        fit = fit_record(_record(zeta, f_n, seed=seed))
        assert fit.zeta == pytest.approx(zeta, rel=0.02)
        assert fit.natural_frequency_Hz == pytest.approx(f_n, rel=1e-3)
        assert fit.damped_frequency_Hz == pytest.approx(f_n * math.sqrt(1 - zeta**2), rel=1e-3)
        assert fit.zeta_logdec == pytest.approx(zeta, rel=0.1)
        assert fit.r2 > 0.99 and fit.rms_residual_m == pytest.approx(1e-5, rel=0.15)
        assert fit.offset_m == pytest.approx(1e-4, abs=3e-6)


def test_window_skips_first_cycle_and_stops_at_the_noise():
    zeta, f_n, noise = 0.05, 10.0, 2e-5
    rec = _record(zeta, f_n, noise=noise, duration=6.0)
    fit = fit_record(rec)
    assert fit.window_s[0] == pytest.approx(1 / (f_n * math.sqrt(1 - zeta**2)), rel=0.01)
    # envelope 5 mm exp(-zeta w_n t) reaches 3 x noise at ln(5e-3 / 6e-5) / (zeta w_n)
    assert fit.window_s[1] == pytest.approx(math.log(5e-3 / (3 * noise)) / (zeta * 2 * np.pi * f_n), rel=0.05)
    assert fit.window_s[1] < 6.0 - 1.0  # the noise-only tail is not fitted


def test_release_transient_in_first_cycle_does_not_bias():
    rec = _record(0.03, 6.0, seed=4)
    t = rec.t_s
    w2 = 2 * np.pi * 6.0 * 6.267
    x = rec.x_m + 0.4e-3 * np.exp(-0.15 * w2 * t) * np.cos(w2 * t)  # second mode, dead within a cycle
    fit = fit_record(replace(rec, x_m=x))
    assert fit.zeta == pytest.approx(0.03, rel=0.02)


def test_log_decrement_closed_form():
    # two peaks a cycle apart: x_k / x_{k+1} = exp(zeta w_n T_d) = exp(2 pi zeta / sqrt(1 - zeta^2))
    for zeta in (0.01, 0.1, 0.5):
        delta = 2 * np.pi * zeta / math.sqrt(1 - zeta**2)
        assert zeta_from_decrement(delta) == pytest.approx(zeta, rel=1e-12)


def test_dynamic_modulus_inverts_euler_bernoulli():
    E, L, h, rho = 0.8e9, 0.1, 1.2e-3, 1160.0
    f = natural_frequency_Hz(E, L, h, rho)
    b = 0.02
    I, A = b * h**3 / 12, b * h
    assert 2 * np.pi * f == pytest.approx(BETA1_L**2 * math.sqrt(E * I / (rho * A * L**4)), rel=1e-12)
    assert dynamic_modulus_Pa(f, L, h, rho) == pytest.approx(E, rel=1e-12)
    assert BETA1_L == pytest.approx(1.8751, abs=1e-4)
    assert math.cos(BETA1_L) * math.cosh(BETA1_L) == pytest.approx(-1.0, abs=1e-12)


def test_laminate_density_is_the_thickness_weighted_mean():
    assert laminate_density_kg_m3(0.0, 1.2e-3, 1175, 1125) == pytest.approx(1125)
    assert laminate_density_kg_m3(1.2e-3, 1.2e-3, 1175, 1125) == pytest.approx(1175)
    assert laminate_density_kg_m3(0.6e-3, 1.2e-3, 1175, 1125) == pytest.approx(1150)


@pytest.fixture(scope="module")
def example_fit(tmp_path_factory):
    """The default synthetic experiment fitted end to end (load-cell + ring-down), with its truth."""
    from fin_designer.calibration.synthetic import SyntheticSpec, generate

    d = tmp_path_factory.mktemp("rd")
    (d / "l.csv").write_text(generate(SyntheticSpec())[0])
    text, truth = generate_ringdown()
    (d / "r.csv").write_text(text)
    return calibrate_file(d / "l.csv", ringdown=d / "r.csv", write=False), truth


def test_synthetic_records_recover_their_truth(example_fit):
    res, truth = example_fit
    for fit, true in zip(res.damping.records, truth):
        assert (fit.specimen, fit.replicate) == (true["specimen"], true["replicate"])
        assert fit.zeta == pytest.approx(true["zeta"], rel=0.03)
        assert fit.natural_frequency_Hz == pytest.approx(true["natural_frequency_Hz"], rel=2e-3)
        # the laminate density comes from the material files, the truth used the same numbers
        assert fit.modulus_Pa == pytest.approx(true["E_Pa"], rel=5e-3)


def test_dynamic_modulus_per_specimen_beside_static(example_fit):
    res, truth = example_fit
    spec = RingdownSpec()
    static = {s.specimen: s.E_Pa for s in res.calibration.specimens}
    for s in res.calibration.damping.specimens:
        true = next(t for t in truth if t["specimen"] == s.specimen)
        assert s.E_dynamic_Pa == pytest.approx(true["specimen_E_Pa"], rel=0.04)
        assert s.E_static_Pa == static[s.specimen]
        assert s.E_dynamic_Pa / s.E_static_Pa == pytest.approx(spec.dynamic_ratio, rel=0.08)


def test_damping_curve_recovers_its_truth(example_fit):
    res, _ = example_fit
    spec, st = RingdownSpec(), RingdownSpec().static
    cal = res.calibration
    assert cal.has_damping and cal.damping.kind == "strain-energy"
    t = np.linspace(cal.damping.t_inner_min_m, cal.damping.t_inner_max_m, 50)
    true = strain_energy_zeta(t - 2 * st.interface_m, st.total_thickness_m, st.E_skin_Pa, st.E_core_Pa,
                              spec.zeta_skin, spec.zeta_core)
    assert np.max(np.abs(cal.damping_ratio_at(t) - true)) < 0.0015  # within 5 % of ~0.03
    assert cal.damping.params["zeta_core"] == pytest.approx(spec.zeta_core, rel=0.05)


def test_damping_curve_on_noise_free_specimens_is_exact():
    E_s, E_c, T = 1e6, 2.5e9, 1.2e-3
    t = np.array([0.3, 0.45, 0.6, 0.75, 0.9, 1.05]) * 1e-3
    z = strain_energy_zeta(t, T, E_s, E_c, 0.3, 0.02)
    specs = [DampingSpecimen(f"S{i}", ti, T, 1150, zi, 0, zi, 1, 1, 1, 0, 1, 3, 1) for i, (ti, zi) in enumerate(zip(t, z))]
    fit = DampingCurves(T, {"E_skin_Pa": E_s, "E_core_Pa": E_c}).fit("strain-energy", specs)
    assert fit.params["zeta_skin"] == pytest.approx(0.3, rel=1e-6)
    assert fit.params["zeta_core"] == pytest.approx(0.02, rel=1e-9)
    assert fit.quality["rmse"] < 1e-12
    lin = DampingCurves(T, None).fit("linear", specs)
    assert lin.quality["loo_rmse"] > 100 * max(fit.quality["loo_rmse"], 1e-15)


def test_core_energy_fraction_limits():
    assert core_energy_fraction(0.0, 1.2e-3, 1e6, 2.5e9) == 0.0
    assert core_energy_fraction(1.2e-3, 1.2e-3, 1e6, 2.5e9) == 1.0
    # a quarter-thickness core still stores ~97.5 % of the energy when E_c / E_s = 2500
    assert core_energy_fraction(0.3e-3, 1.2e-3, 1e6, 2.5e9) == pytest.approx(0.9755, abs=1e-3)


# ---------------------------------------------------------------------------------------------
# the Calibration API the optimiser calls, and the file

COMMON = dict(total_thickness_m=1.2e-3, layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
DAMP = DampingCalibration(kind="strain-energy", params={"zeta_skin": 0.25, "zeta_core": 0.03, "E_skin_Pa": 1e6,
                                                        "E_core_Pa": 2.5e9},
                          total_thickness_m=1.2e-3, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)


def test_has_damping_and_vectorised_damping_ratio():
    plain = Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}, **COMMON)
    assert not plain.has_damping
    with pytest.raises(CalibrationError, match="no damping part"):
        plain.damping_ratio_at(0.6e-3)
    cal = msgspec.structs.replace(plain, damping=DAMP)
    assert cal.has_damping
    z = cal.damping_ratio_at(0.6e-3)
    assert isinstance(z, float)
    grid = np.linspace(0.3e-3, 1.05e-3, 7)
    zs = cal.damping_ratio_at(grid)
    assert isinstance(zs, np.ndarray) and zs.shape == (7,)
    assert zs == pytest.approx([cal.damping_ratio_at(float(g)) for g in grid])
    assert np.all(np.diff(zs) < 0)  # more core, less loss
    assert cal.damping_ratio_at(grid.reshape(7, 1)).shape == (7, 1)
    for bad in (0.29e-3, 1.06e-3, np.array([0.5e-3, 1.2e-3])):
        with pytest.raises(OutOfRangeError, match="outside the damping calibration's tested cores"):
            cal.damping_ratio_at(bad)


def test_damping_round_trips_through_the_file(tmp_path):
    cal = Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}, **COMMON, damping=DAMP)
    path = save_calibration(tmp_path / "c.toml", cal)
    raw = tomllib.loads(path.read_text())  # an independent reader
    assert raw["damping"]["kind"] == "strain-energy" and raw["damping"]["params"]["zeta_core"] == 0.03
    back = load_calibration(path)
    assert back.has_damping and back.damping == cal.damping
    grid = np.linspace(0.3e-3, 1.05e-3, 11)
    assert back.damping_ratio_at(grid) == pytest.approx(cal.damping_ratio_at(grid), rel=1e-15)


def test_file_without_damping_loads_and_bad_damping_table_is_one_clear_error(tmp_path):
    cal = Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}, **COMMON)
    path = save_calibration(tmp_path / "c.toml", msgspec.structs.replace(cal, damping=DAMP))
    assert not load_calibration(save_calibration(tmp_path / "p.toml", cal)).has_damping
    text = path.read_text()
    path.write_text(text.replace("zeta_core = 0.03", "zeta_core = 3.0"))
    with pytest.raises(DataFileError, match="leaves 0 < zeta < 1"):
        load_calibration(path)
    path.write_text(text.replace('kind = "strain-energy"', 'kind = "cubic"'))
    with pytest.raises(DataFileError, match="unknown damping model 'cubic'"):
        load_calibration(path)


def test_shipped_calibration_has_damping_and_is_what_the_command_produces(in_tmp_root, run_cli):
    shipped_text = (in_tmp_root / "calibration" / "calibration.toml").read_text()
    shipped = tomllib.loads(shipped_text)
    assert shipped["damping"]["source"]["path"] == "data/ringdown.csv"
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--out", "fresh.toml")  # not kept: a new file
    assert code == 0, err
    assert "zeta_logdec" in out and "E_dynamic_GPa" in out and "damping: strain-energy" in out
    fresh = tomllib.loads((in_tmp_root / "fresh.toml").read_text())
    shipped.pop("created"), fresh.pop("created")
    # every value, damping included, as shipped: floats within 1e-9 relative (a fit's last digits
    # depend on the machine's BLAS and libm), strings, counts and flags exactly
    assert first_difference(shipped, fresh, rel_tol=1e-9) is None
    assert fresh["damping"]["source"] == shipped["damping"]["source"]
    assert fresh["damping"]["params"]["zeta_core"] == pytest.approx(shipped["damping"]["params"]["zeta_core"], rel=1e-9)
    head = lambda s: [line for line in s.splitlines() if line.startswith("#")][:2]  # noqa: E731
    assert head((in_tmp_root / "fresh.toml").read_text()) == head(shipped_text)  # the command that made it
    cal = load_calibration()
    assert cal.has_damping
    assert 0.02 < cal.damping_ratio_at(cal.t_inner_min_m) < 0.05


def test_user_loadcell_is_never_paired_with_the_example_ringdown(in_tmp_root, run_cli):
    (in_tmp_root / "mine.csv").write_text((in_tmp_root / "data" / "loadcell.csv").read_text())
    code, out, err = run_cli("calibrate", "mine.csv", "--out", "m.toml")
    assert code == 0, err
    assert "damping: not calibrated" in out
    assert not load_calibration(in_tmp_root / "m.toml").has_damping
    code, out, _ = run_cli("calibrate", "data/loadcell.csv", "--no-ringdown", "--out", "n.toml")
    assert code == 0 and not load_calibration(in_tmp_root / "n.toml").has_damping
    code, out, _ = run_cli("calibrate", "mine.csv", "--ringdown", "data/ringdown.csv", "--out", "r.toml", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["damping"]["kind"] == "strain-energy" and len(data["damping"]["records"]) == 18
    assert {"zeta", "zeta_logdec", "damped_frequency_Hz", "r2", "rms_residual_m", "E_dynamic_Pa"} <= set(data["damping"]["records"][0])
    assert load_calibration(in_tmp_root / "r.toml").has_damping


def test_shipped_ringdown_is_labelled_synthetic_and_reproducible(in_tmp_root):
    text = (in_tmp_root / "data" / "ringdown.csv").read_text()
    assert text.startswith("# SYNTHETIC")
    assert_same_table(generate_ringdown(RingdownSpec())[0], text)  # each number to its last printed digit
    recs = read_ringdown(in_tmp_root / "data" / "ringdown.csv")
    loadcell = (in_tmp_root / "data" / "loadcell.csv").read_text()
    for r in recs:  # the same specimens, at the same cores, as the load-cell example
        assert f"\n{r.specimen},{r.t_inner_m * 1e3:.3f}," in loadcell


def test_units_are_converted(tmp_path):
    text, _ = generate_ringdown(replace(RingdownSpec(), duration_s=1.5))
    lines = text.splitlines()
    p = tmp_path / "a.csv"
    p.write_text(text)
    base = read_ringdown(p)
    hdr = next(i for i, line in enumerate(lines) if line.startswith("specimen,"))
    lines[hdr] = lines[hdr].replace("t_s", "t_ms").replace("tip_displacement_mm", "tip_displacement_um")
    for i in range(hdr + 1, len(lines)):
        c = lines[i].split(",")
        c[6] = repr(float(c[6]) * 1e3)
        c[7] = repr(float(c[7]) * 1e3)
        lines[i] = ",".join(c)
    q = tmp_path / "b.csv"
    q.write_text("\n".join(lines) + "\n")
    conv = read_ringdown(q)
    for a, b in zip(base, conv):
        assert b.t_s == pytest.approx(a.t_s, rel=1e-12, abs=1e-15)
        assert b.x_m == pytest.approx(a.x_m, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------------------------------------
# hostile input: one clear line, non-zero exit, nothing written


def _rows(n=400, fs=200.0, f=8.0, zeta=0.03, bad=None, specimens=("S1",)):
    rows = [HEADER]
    for s in specimens:
        for k in range(n):
            t = k / fs
            x = 5 * math.exp(-zeta * 2 * math.pi * f * t) * math.cos(2 * math.pi * f * t) + 0.01 * math.sin(7.7 * k)
            rows.append(f"{s},0.600,1,100,20,1.2,{t:.4f},{x:.4f}")
    if bad:
        bad(rows)
    return "\n".join(rows) + "\n"


def _set(row, col, value):
    def edit(rows):
        c = rows[row].split(",")
        c[col] = value
        rows[row] = ",".join(c)
    return edit


BAD = {
    "missing column": (HEADER.replace(",t_s", "") + "\nS1,0.6,1,100,20,1.2,1\n", r"missing column 't_s'"),
    "misspelt column": (HEADER.replace("tip_displacement_mm", "tip_displacment_mm") + "\nS1,0.6,1,100,20,1.2,0,1\n",
                        r"unknown column 'tip_displacment_mm'; did you mean 'tip_displacement_mm'\?"),
    "unknown time unit": (HEADER.replace("t_s", "t_min") + "\nS1,0.6,1,100,20,1.2,0,1\n",
                          r"column 't_min': unit 'min' .* use 't_s'"),
    "unknown length unit": (HEADER.replace("tip_displacement_mm", "tip_displacement_furlong") + "\nS1,0.6,1,100,20,1.2,0,1\n",
                            r"unit 'furlong' .* use 'tip_displacement_mm'"),
    "no unit": (HEADER.replace("t_s", "t") + "\nS1,0.6,1,100,20,1.2,0,1\n", r"column 't' has no unit; name it 't_s'"),
    "empty file": ("# nothing\n", r"no header and no data"),
    "header only": (HEADER + "\n", r"no data rows"),
    "non-monotonic time": (_rows(bad=_set(50, 6, "0.1")), r"row 51, column 't_s': time does not increase"),
    "repeated time": (_rows(bad=_set(51, 6, "0.2450")), r"row 52, column 't_s': time does not increase"),
    "NaN": (_rows(bad=_set(30, 7, "nan")), r"row 31, column 'tip_displacement_mm': 'nan' is not a finite number"),
    "non-numeric": (_rows(bad=_set(30, 6, "x")), r"row 31, column 't_s': 'x' is not a number"),
    "negative thickness": (_rows(bad=_set(2, 5, "-1.2")), r"row 3, column 'thickness_mm': thickness must be > 0"),
    "zero length": (_rows(bad=_set(2, 3, "0")), r"row 3, column 'length_mm': length must be > 0"),
    "core thicker than specimen": (_rows(bad=_set(2, 1, "1.5")), r"t_inner must be between 0 and the specimen thickness"),
    "dimension changes": (_rows(bad=_set(9, 4, "21")), r"row 10, column 'width_mm': width differs"),
    "too few samples": (_rows(n=10), r"has 10 samples; a ring-down fit needs >= 20"),
    "too few cycles": (_rows(n=60), r"only 2\.\d oscillation cycles; a ring-down fit needs the first cycle plus >= 3"),
    "flat record": ("\n".join([HEADER] + [f"S1,0.6,1,100,20,1.2,{k / 200:.4f},0.5" for k in range(400)]) + "\n",
                    r"constant \(flat record\)"),
    "noise only": ("\n".join([HEADER] + [f"S1,0.6,1,100,20,1.2,{k / 200:.4f},{v:.4f}" for k, v in
                                         enumerate(np.random.default_rng(1).normal(0, 0.01, 400))]) + "\n", r"no oscillation stands out of the noise"),
    "undersampled": (_rows(n=400, fs=20.0, f=8.0), r"samples per cycle; sample at >= 10 per cycle"),
    "wrong field count": (_rows(bad=lambda rows: rows.insert(3, "S1,0.6,1")), r"row 4: 3 fields"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_ringdown_one_line_no_output(in_tmp_root, run_cli, case):
    text, pattern = BAD[case]
    (in_tmp_root / "bad.csv").write_text(text)
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--ringdown", "bad.csv", "--out", "out.toml",
                             "--plot", "fig.png")
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err and "bad.csv" in lines[0]
    assert re.search(pattern, lines[0]), lines[0]
    assert not (in_tmp_root / "out.toml").exists() and not (in_tmp_root / "fig.png").exists()
    assert not list(in_tmp_root.glob(".out.toml*"))


def test_missing_ringdown_file_is_one_line(in_tmp_root, run_cli):
    code, _, err = run_cli("calibrate", "data/loadcell.csv", "--ringdown", "nope.csv", "--out", "o.toml")
    assert code != 0 and len(err.strip().splitlines()) == 1 and "ring-down CSV not found" in err
    assert not (in_tmp_root / "o.toml").exists()


def test_reader_errors_are_data_file_errors(tmp_path):
    p = tmp_path / "b.csv"
    p.write_text(BAD["NaN"][0])
    with pytest.raises(DataFileError) as info:
        read_ringdown(p)
    assert info.value.row == 31 and info.value.column == "tip_displacement_mm"


# ---------------------------------------------------------------------------------------------
# the plot's damping panel, and the range used without a damping calibration


def test_plot_has_a_damping_panel_only_with_damping(in_tmp_root, run_cli):
    from PIL import Image

    assert run_cli("calibrate", "data/loadcell.csv", "--out", "a.toml", "--plot", "a.png")[0] == 0
    assert run_cli("calibrate", "data/loadcell.csv", "--no-ringdown", "--out", "b.toml", "--plot", "b.png")[0] == 0
    wa, ha = Image.open(in_tmp_root / "a.png").size
    wb, hb = Image.open(in_tmp_root / "b.png").size
    assert wa > 1.4 * wb and abs(ha - hb) < 0.2 * hb  # a second panel beside Fig. 6 (cropped tight)


def test_uncalibrated_damping_range_is_read_from_the_core_material_file(in_tmp_root):
    from fin_designer.materials import load_material, uncalibrated_damping_range

    lo, hi = uncalibrated_damping_range()
    assert 0 < lo < hi < 0.2  # a structural damping ratio of a mostly glassy laminate, not [0.02, 0.5]
    core, skin = load_material("VeroWhitePlus"), load_material("TangoBlackPlus")
    assert (lo, hi) == core.laminate_damping_ratio_range
    assert skin.loss_factor > core.loss_factor  # the elastomer is far lossier than the rigid core
    for m in (core, skin):
        assert m.loss_factor_range[0] <= m.loss_factor <= m.loss_factor_range[1]
        assert "estimate" in m.sources["loss_factor_range"]
    # zeta = eta / 2 of the core, bounded by the core's loss factor range (docs/calibration.md)
    assert lo == pytest.approx(core.loss_factor_range[0] / 2)
    path = in_tmp_root / "materials" / "VeroWhitePlus.toml"
    path.write_text(path.read_text().replace("laminate_damping_ratio_range = [0.015, 0.06]",
                                             "laminate_damping_ratio_range = [0.01, 0.05]"))
    assert uncalibrated_damping_range() == (0.01, 0.05)


def test_shipped_synthetic_damping_lies_inside_the_uncalibrated_range(in_tmp_root):
    from fin_designer.materials import uncalibrated_damping_range

    lo, hi = uncalibrated_damping_range()
    zlo, zhi = load_calibration().damping.ratio_range
    assert lo <= zlo < zhi <= hi


def test_missing_or_unsourced_damping_range_is_one_clear_error(in_tmp_root):
    from fin_designer.materials import load_material, uncalibrated_damping_range

    path = in_tmp_root / "materials" / "VeroWhitePlus.toml"
    text = path.read_text()
    path.write_text(text.replace('laminate_damping_ratio_range = "', 'old_range = "'))
    with pytest.raises(DataFileError, match="laminate_damping_ratio_range has no source"):
        load_material("VeroWhitePlus")
    path.write_text(text.replace("laminate_damping_ratio_range = [0.015, 0.06]\n", ""))
    with pytest.raises(DataFileError, match="no laminate_damping_ratio_range; add one"):
        uncalibrated_damping_range()
    path.write_text(text.replace("laminate_damping_ratio_range = [0.015, 0.06]", "laminate_damping_ratio_range = [0.1, 1.5]"))
    with pytest.raises(DataFileError, match=r"\[laminate_damping_ratio_range #2\] must be less than 1.0, got 1.5"):
        uncalibrated_damping_range()


def test_damping_model_choice_and_request(tmp_path):
    T = 1.2e-3
    t = np.array([0.3, 0.45, 0.6, 0.75, 0.9, 1.05]) * 1e-3
    E = {"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}

    def specs(z):
        return [DampingSpecimen(f"S{i}", ti, T, 1150, zi, 0, zi, 1, 1, 1, 0, 1, 3, 1) for i, (ti, zi) in enumerate(zip(t, z))]

    line = specs(0.08 - 40.0 * t)  # a straight fall the strain-energy law cannot follow
    curves = DampingCurves(T, E)
    fits = {k: curves.fit(k, line) for k in curves.KINDS}
    kind, why = curves.choose(fits, "auto")
    assert kind == "linear" and "clearly better" in why
    law = specs(strain_energy_zeta(t, T, 1e6, 2.5e9, 0.3, 0.02))
    fits = {k: curves.fit(k, law) for k in curves.KINDS}
    assert curves.choose(fits, "auto")[0] == "strain-energy"
    assert curves.choose(fits, "linear") == ("linear", "requested with --damping-model linear")
    without_E = DampingCurves(T, None)
    no_E = {k: without_E.fit(k, law) for k in curves.KINDS}
    assert "three-layer modulus fit" in no_E["strain-energy"].error
    assert without_E.choose(no_E, "auto")[0] == "linear"
    with pytest.raises(CalibrationError, match="--damping-model strain-energy cannot be fitted"):
        without_E.choose(no_E, "strain-energy")


def test_cli_damping_model_linear(in_tmp_root, run_cli):
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--damping-model", "linear", "--out", "l.toml")
    assert code == 0, err
    assert "damping: linear" in out
    assert load_calibration(in_tmp_root / "l.toml").damping.kind == "linear"


def test_ringdown_warnings_narrow_cores_and_unknown_specimen(in_tmp_root, run_cli):
    lines = (in_tmp_root / "data" / "ringdown.csv").read_text().splitlines()
    keep = [l for l in lines if not l.startswith(("S1,", "S6,"))]
    keep = [l.replace("S5,", "X5,", 1) if l.startswith("S5,") else l for l in keep]
    (in_tmp_root / "narrow.csv").write_text("\n".join(keep) + "\n")
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--ringdown", "narrow.csv", "--out", "n.toml")
    assert code == 0, err
    assert "ring-down cores span 0.45-0.9 mm, narrower than the load-cell 0.3-1.05 mm" in err
    assert "ring-down specimen 'X5' is not in the load-cell data" in err
    cal = load_calibration(in_tmp_root / "n.toml")
    assert cal.damping_ratio_at(0.6e-3) > 0
    with pytest.raises(OutOfRangeError):
        cal.damping_ratio_at(0.3e-3)  # calibrated for E, not for damping
    x5 = next(s for s in cal.damping.specimens if s.specimen == "X5")
    assert math.isnan(x5.E_static_Pa)
