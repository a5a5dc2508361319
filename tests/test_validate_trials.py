"""The trials reader: speeds and video tracks, the window reduction, and every malformed file."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fin_designer.errors import DataFileError
from fin_designer.validate.trials import MAX_GAP_S, read_trials, window_speed


def _write(tmp_path, text, name="trials.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _track_rows(fin, trial, t, x_m, y_m, unit="mm"):
    f = {"mm": 1e3, "cm": 1e2, "m": 1.0}[unit]
    return [f"{fin},{trial},{ti:.6f},{xi * f:.6f},{yi * f:.6f}" for ti, xi, yi in zip(t, x_m, y_m)]


def test_speeds_file_is_read_in_si_per_fin(in_tmp_root):
    p = _write(in_tmp_root, "# a comment\nfin,trial,speed_cm_s,power_mW\nFin1,1,5.0,2.0\nFin1,2,5.4,\n"
                            "\nFin2,1,4.0,1.0\nFin2,2,4.2,1.2\n")
    tr = read_trials(p)
    assert tr.kind == "speeds" and tr.names() == ["Fin1", "Fin2"] and not tr.synthetic
    f1, f2 = tr.fins
    assert f1.speeds_m_s.tolist() == pytest.approx([0.05, 0.054]) and f1.n == 2
    assert f1.mean_m_s == pytest.approx(0.052) and f1.sd_m_s == pytest.approx(np.std([0.05, 0.054], ddof=1))
    assert f1.power_W.tolist() == pytest.approx([2e-3])  # the empty cell is an unmeasured power
    assert f2.power_W.tolist() == pytest.approx([1e-3, 1.2e-3])
    from fin_designer.optimize.solutions import load_solutions

    shipped = load_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml")
    assert f1.design == shipped.get("Fin1").design  # looked up in studies/paper/solutions.toml


def test_genes_in_columns_name_a_fin_not_in_the_solutions_file(in_tmp_root):
    p = _write(in_tmp_root, "fin,trial,speed_m_s,amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio\n"
                            "Mine,a,0.03,0.3,1.5,9.8,3.1,1.94,0.29\nMine,b,0.031,0.3,1.5,9.8,3.1,1.94,0.29\n")
    (fin,) = read_trials(p).fins
    assert fin.name == "Mine" and fin.design.length_m == pytest.approx(0.098)
    assert fin.design.modulus_Pa == pytest.approx(1.94e9) and fin.mean_m_s == pytest.approx(0.0305)


def test_synthetic_mark_in_a_comment_is_carried(in_tmp_root):
    tr = read_trials(in_tmp_root / "data" / "trials.csv")
    assert tr.synthetic and len(tr.sha256) == 64
    assert all(f.n >= 2 for f in tr.fins)


def test_window_speed_of_a_straight_constant_swim_is_exact():
    # from rest: x = a t^2 / 2 up to 3 s, then constant speed U along a slanted line
    U, a = 0.04, 0.04 / 3
    t = np.linspace(0, 11, 331)
    s = np.where(t < 3, a * t ** 2 / 2, a * 9 / 2 + U * (t - 3))
    v, why = window_speed(t, s * 0.6, s * 0.8, 10.0, 5.0)
    assert why is None and v == pytest.approx(U, rel=1e-12)


def test_irregular_frames_and_a_few_missing_ones_are_allowed():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.02, 0.05, 400))
    t = t[t < 10.5]
    U = 0.025
    x = U * t
    x[100:108] = np.nan  # eight missed frames (< MAX_GAP_S)
    v, why = window_speed(np.concatenate([[0.0], t]), np.concatenate([[0.0], x]), np.zeros(t.size + 1), 10.0, 5.0)
    assert why is None and v == pytest.approx(U, rel=1e-12)


def test_a_gap_longer_than_allowed_and_a_short_track_are_problems():
    t = np.arange(0, 10.01, 0.04)
    x = 0.03 * t
    x[(t > 6) & (t < 6 + MAX_GAP_S + 0.1)] = np.nan
    assert math.isnan(window_speed(t, x, 0 * t, 10.0, 5.0)[0])
    v, why = window_speed(t[t < 9.5], x[t < 9.5], 0 * t[t < 9.5], 10.0, 5.0)
    assert math.isnan(v) and "too short" in why


def test_tracks_file_reduces_to_the_window_speed_in_any_length_unit(in_tmp_root):
    t = np.arange(0, 10.05, 1 / 30)
    rows = (_track_rows("Fin1", 1, t, 0.05 * t, 0.01 * t, "cm") + _track_rows("Fin1", 2, t, 0.048 * t, 0 * t, "cm")
            + _track_rows("Fin2", 1, t, 0 * t, 0.03 * t, "cm"))
    rows[40] = "Fin1,1,%.6f,," % t[40]  # a missed frame
    p = _write(in_tmp_root, "fin,trial,t_s,x_cm,y_cm\n" + "\n".join(rows) + "\n")
    tr = read_trials(p)
    assert tr.kind == "tracks"
    assert tr.fins[0].speeds_m_s.tolist() == pytest.approx([math.hypot(0.05, 0.01), 0.048], rel=1e-6)
    assert tr.fins[1].speeds_m_s.tolist() == pytest.approx([0.03], rel=1e-6)


def test_tracks_power_samples_are_averaged_over_the_window(in_tmp_root):
    t = np.arange(0, 10.01, 0.05)
    rows = [f"Fin1,1,{ti:.4f},{30 * ti:.6f},0,{ti:.6f}" for ti in t]  # P = t W: mean over 5..10 s is 7.5 W
    p = _write(in_tmp_root, "fin,trial,t_s,x_mm,y_mm,power_W\n" + "\n".join(rows) + "\n")
    (fin,) = read_trials(p).fins
    assert fin.power_W.tolist() == pytest.approx([7.5], rel=1e-9)


HOSTILE = {
    "missing column": ("fin,trial\nFin1,1\n", "missing column 'speed_cm_s'"),
    "missing trial column": ("fin,speed_cm_s\nFin1,5\n", "missing column 'trial'"),
    "unknown fin": ("fin,trial,speed_cm_s\nFin9,1,5\n", "unknown fin 'Fin9'"),
    "negative speed": ("fin,trial,speed_cm_s\nFin1,1,5\nFin1,2,-1\n", "negative speed"),
    "not a number": ("fin,trial,speed_cm_s\nFin1,1,fast\n", "is not a number"),
    "unit in a cell": ("fin,trial,speed_cm_s\nFin1,1,5.2 cm/s\n", "mixed units"),
    "two speed units": ("fin,trial,speed_cm_s,speed_m_s\nFin1,1,5,0.05\n", "mixed units"),
    "x and y units differ": ("fin,trial,t_s,x_mm,y_cm\nFin1,1,0,0,0\n", "mixed units"),
    "no unit": ("fin,trial,speed\nFin1,1,5\n", "has no unit"),
    "unknown unit": ("fin,trial,speed_kn\nFin1,1,5\n", "unit 'kn'"),
    "duplicate trial": ("fin,trial,speed_cm_s\nFin1,1,5\nFin1,1,5.1\n", "already given on row 2"),
    "ragged row": ("fin,trial,speed_cm_s\nFin1,1\n", "fields but the header has 3"),
    "header only": ("fin,trial,speed_cm_s\n", "no data rows"),
    "speeds and tracks": ("fin,trial,speed_cm_s,t_s,x_mm,y_mm\nFin1,1,5,0,0,0\n", "not both"),
    "partial genes": ("fin,trial,speed_cm_s,length_cm\nFin1,1,5,10\n", "missing gene column"),
    "non-monotonic time": ("fin,trial,t_s,x_mm,y_mm\nFin1,1,0,0,0\nFin1,1,0.2,1,0\nFin1,1,0.1,2,0\n",
                           "column 't_s': time 0.1 s does not increase"),
    "short track": ("fin,trial,t_s,x_mm,y_mm\n" + "\n".join(f"Fin1,1,{k * 0.1:.1f},{k},0" for k in range(80)) + "\n",
                    "is too short"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_malformed_trials_get_one_line_and_exit_nonzero(case, run_cli, in_tmp_root):
    text, expected = HOSTILE[case]
    p = _write(in_tmp_root, text, "bad.csv")
    code, out, err = run_cli("validate", p, "--fit", "body.drag_coefficient", "--out", "fit.toml", "--plot", "v.png")
    assert code != 0
    assert err.count("\n") == 1 and err.startswith("fin-designer: error: ") and "Traceback" not in err
    assert expected in err, err
    assert str(p) in err
    assert not (in_tmp_root / "fit.toml").exists() and not (in_tmp_root / "v.png").exists()
    with pytest.raises(DataFileError):
        read_trials(p)


def test_the_window_reduction_reproduces_the_models_own_speed_from_its_path():
    # The model's speed is |X(10) - X(5)| / 5 over its centre-of-mass path; reducing that path as a
    # track must give the same number, or validate would compare unlike quantities.
    from fin_designer.robot import load_robot
    from fin_designer.simulate import swim
    from fin_designer.optimize.solutions import load_solutions

    for sol in load_solutions().solutions[:2]:
        r = swim(sol.design, load_robot(), series=True)
        v, why = window_speed(r.series.t_s, r.series.x_m, r.series.y_m, 10.0, 5.0)
        assert why is None and v == pytest.approx(r.speed_m_s, rel=1e-6)


def test_synthetic_video_tracks_read_back_to_the_true_speeds(in_tmp_root):
    from dataclasses import replace

    from fin_designer.robot import load_robot
    from fin_designer.simulate import swim_batch
    from fin_designer.optimize.solutions import load_solutions
    from fin_designer.validate.synthetic import SyntheticSpec, TrackSpec, generate_tracks, true_robot

    sols, spec = load_solutions(), replace(SyntheticSpec(), speed_sd=0.0, trials=2)
    text = generate_tracks(sols, load_robot(), spec, TrackSpec(noise_m=0.0))
    assert ",,\n" in text  # some frames dropped
    tr = read_trials(_write(in_tmp_root, text, "tracks.csv"))
    assert tr.synthetic and tr.kind == "tracks"
    from fin_designer.optimize.printed import printed_design

    truth = swim_batch(np.array([printed_design(s).to_genes() for s in sols.solutions]), true_robot(load_robot(), spec))
    for fin, v in zip(tr.fins, truth.speed_m_s):
        assert fin.speeds_m_s == pytest.approx([v, v], rel=2e-3)  # positions written to 0.01 mm
