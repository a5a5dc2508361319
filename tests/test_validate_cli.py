"""`fin-designer validate TRIALS.csv`: Table II, its summary, JSON in SI, the plot."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from fin_designer.robot import load_robot
from fin_designer.simulate import swim_batch
from fin_designer.optimize.solutions import load_solutions


def _file_means(path):
    """Per-fin mean speed (m/s) and sample sd, read with the csv module, not the package's reader."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    by_fin: dict[str, list[float]] = {}
    for row in csv.DictReader(io.StringIO("\n".join(lines))):
        by_fin.setdefault(row["fin"], []).append(float(row["speed_cm_s"]) / 100)
    return {k: (np.mean(v), np.std(v, ddof=1), len(v)) for k, v in by_fin.items()}


def test_json_is_table_two_in_si_with_an_independent_summary(run_cli, in_tmp_root):
    code, out, err = run_cli("validate", "data/trials.csv", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["synthetic"] is True and d["trials"]["synthetic"] is True
    means = _file_means(in_tmp_root / "data" / "trials.csv")
    sols = load_solutions()
    from fin_designer.calibration import load_calibration

    cal = load_calibration()

    def printed(design):  # the part that gets printed, by the export's snapping rule
        g = design.to_genes()
        core = cal.snap(design.modulus_Pa)
        g[4], g[5] = core.modulus_achieved_Pa, float(cal.damping_ratio_at(core.t_inner_m))
        return g

    genes = np.array([printed(sols.get(f["name"]).design) for f in d["trials"]["fins"]])
    sim = swim_batch(genes, load_robot()).speed_m_s
    for f, v in zip(d["trials"]["fins"], sim):
        mean, sd, n = means[f["name"]]
        # validate swims the solutions file's genes (written on another machine, with the calibration
        # of then); these are the printed part's as computed here: the same part within 1e-9
        assert f["simulated_m_s"] == pytest.approx(v, rel=1e-9)
        assert f["measured_mean_m_s"] == pytest.approx(mean, rel=1e-12)
        assert f["measured_sd_m_s"] == pytest.approx(sd, rel=1e-9) and f["n_trials"] == n
        assert f["difference_m_s"] == pytest.approx(v - mean) and f["ratio"] == pytest.approx(v / mean)
    meas = np.array([means[f["name"]][0] for f in d["trials"]["fins"]])
    s = d["trials"]["summary"]
    assert s["mae_m_s"] == pytest.approx(np.mean(np.abs(sim - meas)))
    assert s["bias_m_s"] == pytest.approx(np.mean(sim - meas))
    assert s["rank_agrees"] == (list(np.argsort(-sim)) == list(np.argsort(-meas)))
    assert d["profile_written"] is None and "fit" not in d


def test_text_table_marks_synthetic_data_and_summarises(run_cli, in_tmp_root):
    code, out, err = run_cli("validate", "data/trials.csv")
    assert code == 0, err
    first, second = out.splitlines()[:2]
    assert first.startswith("solutions: studies/paper/solutions.toml (the shipped paper study's fins")  # issue 21
    assert second.startswith("SYNTHETIC")
    for head in ("simulated_cm_s", "measured_cm_s", "sd_cm_s", "trials", "sim-meas_cm_s", "sim/meas"):
        assert head in out
    assert "mean absolute error" in out and "bias" in out and "ranking" in out
    assert not list(in_tmp_root.glob("*.toml"))  # without --fit/--out nothing is written


def test_ranking_disagreement_is_reported(run_cli, in_tmp_root):
    p = in_tmp_root / "swapped.csv"
    p.write_text("fin,trial,speed_cm_s\nFin1,1,2.0\nFin1,2,2.1\nFin4,1,5.0\nFin4,2,5.2\n")
    code, out, err = run_cli("validate", p)
    assert code == 0, err
    assert "ranking DIFFERS" in out and "SYNTHETIC" not in out
    code, out, _ = run_cli("validate", p, "--json")
    assert json.loads(out)["trials"]["summary"]["rank_agrees"] is False
    assert json.loads(out)["trials"]["summary"]["spearman"] == pytest.approx(-1.0)


def test_tracks_through_the_cli_give_the_window_speed(run_cli, in_tmp_root):
    t = np.arange(0, 10.2, 1 / 25)
    rows = [f"Fin2,{k},{ti:.4f},{(30 + k) * ti:.5f},{2 * ti:.5f}" for k in (1, 2, 3) for ti in t]
    p = in_tmp_root / "tracks.csv"
    p.write_text("fin,trial,t_s,x_mm,y_mm\n" + "\n".join(rows) + "\n")
    code, out, err = run_cli("validate", p, "--json")
    assert code == 0, err
    (fin,) = json.loads(out)["trials"]["fins"]
    expect = np.mean([np.hypot(30 + k, 2) * 1e-3 for k in (1, 2, 3)])
    assert fin["measured_mean_m_s"] == pytest.approx(expect, rel=1e-9) and fin["n_trials"] == 3


def test_plot_is_a_png_with_both_profiles(run_cli, in_tmp_root):
    code, out, err = run_cli("validate", "data/trials.csv", "--fit", "body.drag_coefficient", "--plot", "v.png")
    assert code == 0, err
    assert "wrote v.png" in out
    import matplotlib.image as mpimg  # independent reader of the file written

    img = mpimg.imread(in_tmp_root / "v.png")
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not a blank canvas
    code, _, err = run_cli("validate", "data/trials.csv", "--plot", "v.pdf")
    assert code != 0 and ".png" in err


def test_summary_of_the_papers_table_two_matches_hand_arithmetic():
    # Clark, Wang, Tan & McKinley, ICES 2014, Table II (cm/s), as quoted in docs/validation.md:
    # "Simulation" 5.17 / 5.39 / 5.62 / 4.97, "Reality" 7.43 / 4.00 / 5.00 / 4.90 (Fin1 is "notably
    # faster in reality")
    from fin_designer.validate.compare import summarize

    names = ["Fin1", "Fin2", "Fin3", "Fin4"]
    simulated = [5.17, 5.39, 5.62, 4.97]
    measured = [7.43, 4.00, 5.00, 4.90]
    mae, bias, rel, rho, agrees, m_order, s_order = summarize(names, simulated, measured)
    assert mae == pytest.approx((2.26 + 1.39 + 0.62 + 0.07) / 4)      # 1.085 cm/s
    assert bias == pytest.approx((-2.26 + 1.39 + 0.62 + 0.07) / 4)    # -0.045 cm/s: under-predicts
    assert rel == pytest.approx(np.mean([2.26 / 7.43, 1.39 / 4.00, 0.62 / 5.00, 0.07 / 4.90]))  # 19.7 %
    assert rho == pytest.approx(0.0, abs=1e-12)  # rank differences -2, 2, 1, -1: 1 - 6*10/(4*15) = 0
    assert agrees is False
    assert m_order == ("Fin1", "Fin3", "Fin4", "Fin2") and s_order == ("Fin3", "Fin2", "Fin1", "Fin4")


def test_the_docs_quote_table_two_the_right_way_round():
    """docs/validation.md's table has simulation first and the tank second, as the paper's Table II."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "validation.md").read_text(encoding="utf-8")
    assert "| fin | simulated cm/s | measured cm/s | sim - meas cm/s | sim / meas |" in text
    for row in ("| Fin1 | 5.17 | 7.43 | -2.26 | 0.70 |", "| Fin2 | 5.39 | 4.00 | +1.39 | 1.35 |",
                "| Fin3 | 5.62 | 5.00 | +0.62 | 1.12 |", "| Fin4 | 4.97 | 4.90 | +0.07 | 1.01 |"):
        assert row in text
    text = " ".join(text.split())  # the prose wraps
    assert "bias -0.045 cm/s" in text and "tank Fin1 > Fin3 > Fin4 > Fin2, model Fin3 > Fin2 > Fin1 > Fin4" in text
