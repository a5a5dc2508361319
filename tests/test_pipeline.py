"""The main job end to end on tiny settings: every stage runs and every promised file exists."""

import csv
import json

import numpy as np

import lib3mf
import pytest
import trimesh

from fin_designer.calibration import load_calibration
from fin_designer.design import GENE_NAMES
from fin_designer.optimize.select import part_distance
from fin_designer.optimize.store import StudyStore
from fin_designer.optimize.solutions import DEFAULT_SEPARATION, load_solutions


@pytest.mark.slow
def test_pipeline_end_to_end(in_tmp_root, run_cli):
    out = in_tmp_root / "run"
    code, stdout, stderr = run_cli("pipeline", "--out", out, "--population", 24, "--generations", 4,
                                   "--replicates", 1, "--count", 2, "--workers", 1, "--seed", 3, "--min-speed", 0.5)
    assert code == 0, stderr
    assert "speed cm/s" in stdout and "Fin2" in stdout and "summary" in stdout

    summary = json.loads((out / "summary.json").read_text())
    assert [f["name"] for f in summary["fins"]] == ["Fin1", "Fin2"]
    assert all(f["speed_m_s"] >= 0.005 for f in summary["fins"])  # --min-speed 0.5 cm/s
    from fin_designer.pipeline import STAGES

    times = summary["stage_times_s"]  # every documented stage timed, in order, and their total
    assert list(times) == [*STAGES, "total"]
    assert all(isinstance(v, float) and v > 0 for v in times.values())
    assert times["total"] == pytest.approx(sum(times[k] for k in STAGES))
    assert "stages: calibrate " in stdout and "select " in stdout
    assert (out / "calibration.toml").is_file() and (out / "calibration-fig6.png").stat().st_size > 0
    assert (out / "study" / "study.sqlite").is_file() and (out / "study" / "front.csv").is_file()
    assert "printable cores" in stdout  # the output says which stiffness search ran
    assert len(list((out / "figures").glob("*.png"))) >= 4

    sols = load_solutions(out / "study" / "solutions.toml")
    assert sols.names() == ["Fin1", "Fin2"]
    cal = load_calibration(out / "calibration.toml")
    with open(out / "study" / "front.csv", newline="") as fh:
        front = [tuple(float(r[g]) for g in GENE_NAMES) for r in csv.DictReader(fh)]
    store = StudyStore.open(out / "study")
    every = store.individuals("WHERE feasible = 1")
    store.close()
    feasible = [tuple(float(every[g][i]) for g in GENE_NAMES) for i in range(len(every["id"]))]
    # the named fins are distinct printed parts, printable without a skin warning
    parts = [(s.design.length_m, s.design.height_m, s.design.modulus_Pa) for s in sols.solutions]
    assert part_distance(np.array(parts[0]), np.array(parts[1])) >= DEFAULT_SEPARATION
    assert not [w for w in summary["warnings"] if "skin" in w]
    for fin in summary["fins"]:
        chosen = sols.get(fin["name"]).design
        # target = the selected design's gene; achieved = the calibration's E of the whole-layer
        # core actually exported, and no other allowed core (whole-layer skins >= the minimum)
        # comes closer
        assert fin["modulus_target_Pa"] == chosen.modulus_Pa
        assert fin["t_inner_m"] == pytest.approx(fin["core_layers"] * cal.layer_pitch_m, rel=1e-12)
        assert fin["modulus_achieved_Pa"] == pytest.approx(cal.modulus_at(fin["t_inner_m"]), rel=1e-12)
        best = min(abs(c.modulus_achieved_Pa - chosen.modulus_Pa) for c in cal.allowed_cores())
        assert fin["core_layers"] in [c.layers for c in cal.allowed_cores()]
        assert abs(fin["modulus_achieved_Pa"] - chosen.modulus_Pa) == pytest.approx(best, rel=1e-9, abs=1e-3)
    for fin in summary["fins"]:
        d = out / "exports" / fin["name"]
        names = {p.name for p in d.iterdir()}
        assert {f"{fin['name']}.3mf", f"{fin['name']}.step", f"{fin['name']}-build.json"} <= names
        # independent re-read: lib3mf strict for the 3MF, trimesh for the STLs
        model = lib3mf.get_wrapper().CreateModel()
        reader = model.QueryReader("3mf")
        reader.SetStrictModeActive(True)
        from fin_designer.export.threemf import _locale_kept

        with _locale_kept():  # lib3mf leaves the C locale behind
            reader.ReadFromFile(str(d / f"{fin['name']}.3mf"))
        assert reader.GetWarningCount() == 0
        for stl in d.glob("*.stl"):
            mesh = trimesh.load(stl, force="mesh")
            assert mesh.is_watertight and mesh.bounds[0].min() >= 0
        # the design exported is the design the study selected: the build sheet's genes are,
        # bit for bit, the solutions file's, which is a design of the study's front
        sheet = json.loads((d / f"{fin['name']}-build.json").read_text())
        chosen = sols.get(fin["name"]).design
        assert sheet["name"] == fin["name"]
        assert sheet["genes"]["si"] == {g: getattr(chosen, g) for g in GENE_NAMES}
        assert tuple(sheet["genes"]["si"][g] for g in GENE_NAMES) in (front if sols.get(fin["name"]).predicted[
            "front_distance"] == 0 else feasible)
        assert sheet["layup"]["modulus_target_Pa"] == fin["modulus_target_Pa"]
        assert sheet["layup"]["modulus_achieved_Pa"] == fin["modulus_achieved_Pa"]
        assert sheet["predicted"]["speed_m_s"] == fin["speed_m_s"]
        # issue 17: the prediction is the printed part's. The study searched printable cores, so the
        # design is an allowed core exactly, and a swim at the build sheet's printed E and damping
        # reproduces the solutions file's prediction (to 0.1 %)
        from fin_designer.robot import load_robot
        from fin_designer.simulate import swim

        assert sheet["layup"]["modulus_achieved_Pa"] == chosen.modulus_Pa
        assert sheet["layup"]["damping_ratio"] == pytest.approx(chosen.damping_ratio, rel=1e-12)
        assert sols.get(fin["name"]).part.core_layers == sheet["layup"]["core_layers"]
        printed = {**sheet["genes"]["si"], "modulus_Pa": sheet["layup"]["modulus_achieved_Pa"],
                   "damping_ratio": sheet["layup"]["damping_ratio"]}
        from fin_designer.design import FinDesign

        again = swim(FinDesign(**printed), load_robot())
        want = sols.get(fin["name"]).predicted
        for key in ("speed_m_s", "efficiency", "power_W"):
            assert getattr(again, key) == pytest.approx(want[key], rel=1e-3)
        # issue 12: the build sheet names the calibration file the pipeline wrote, with its hash
        from fin_designer.fileio import sha256_file

        assert sheet["calibration"]["path"] == "run/calibration.toml"
        assert sheet["calibration"]["sha256"] == sha256_file(out / "calibration.toml")
        assert sheet["calibration"]["synthetic"] is True  # data/loadcell.csv is SYNTHETIC
    # no written file holds the run's absolute path
    assert str(in_tmp_root) not in (out / "summary.json").read_text()
    assert summary["calibration"] == "calibration.toml" and summary["fins"][0]["directory"] == "exports/Fin1"
    # nothing left behind from atomic writes
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]


def test_pipeline_rerun_continues_and_fresh_restarts(in_tmp_root, run_cli):
    out = in_tmp_root / "run"
    args = ("pipeline", "--out", out, "--population", 8, "--generations", 2, "--replicates", 1,
            "--count", 1, "--workers", 1, "--min-speed", 0, "--no-step")
    code, stdout, _ = run_cli(*args)
    assert code == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["study"]["reused"] is False and "reused" not in stdout
    code, stdout, _ = run_cli(*args)  # finished study: continues (nothing to do), same result
    assert code == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["fins"] == first["fins"]
    # issue 21: the rerun says it reused the stored study, with that study's own time, not "0 s"
    stored = again["study"]["stored"]
    assert again["study"]["reused"] is True and stored["wall_time_s"] >= 0
    assert stored["created_utc"] <= stored["finished_utc"]
    line = [x for x in stdout.splitlines() if x.startswith("study: ")][0]
    assert "reused the stored study: nothing left to run; it was made" in line
    assert f"which took {stored['wall_time_s']:.0f} s" in line
    code, _, err = run_cli(*args, "--population", 10)  # different settings, same run dir
    assert code != 0 and "--fresh" in err and err.count("\n") == 1
    assert run_cli(*args, "--population", 10, "--fresh")[0] == 0


def test_pipeline_on_the_j750_end_to_end(in_tmp_root, run_cli):
    """Issue 21 item 2: `pipeline --printer j750` calibrates for the J750 (44 whole 27 um layers for
    the 1.2 mm fin), exports on it and the report links the J750's files."""
    out = in_tmp_root / "j750"
    code, stdout, stderr = run_cli("pipeline", "--out", out, "--printer", "j750", "--population", 12,
                                   "--generations", 2, "--replicates", 1, "--count", 1, "--workers", 1,
                                   "--min-speed", 0, "--no-step")
    assert code == 0, stderr
    cal = load_calibration(out / "calibration.toml")
    assert cal.printer == "j750" and cal.total_layers() == 44
    sheet = json.loads((out / "exports" / "Fin1-j750" / "Fin1-build.json").read_text())
    assert sheet["printer"]["name"] == "j750" and sheet["layup"]["total_layers"] == 44
    assert "prints as 44 layers = 1.188 mm (-0.012 mm, -1.0% from the robot's fin" in stdout
    assert (out / "exports" / "Fin1-j750" / "Fin1-Agilus30.stl").is_file()
    assert "--printer j750" in [line for line in stdout.splitlines() if "fin-designer export" in line][0]
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "exports/Fin1-j750/Fin1-Agilus30.stl" in html and "exports/Fin1-j750/Fin1-VeroPureWhite.stl" in html


def test_pipeline_with_graded_cores_names_and_exports_stepped_fins(in_tmp_root, run_cli):
    """`pipeline --stiffness graded`: one flag gives a graded study, graded named fins and their
    stepped print files; each build sheet's printed part reproduces its named fin's prediction."""
    from fin_designer.simulate import swim
    from fin_designer.optimize.solutions import load_solutions

    out = in_tmp_root / "graded"
    code, stdout, err = run_cli("pipeline", "--out", out, "--stiffness", "graded", "--population", 12,
                                "--generations", 2, "--replicates", 1, "--count", 2, "--workers", 1,
                                "--min-speed", 0, "--no-step")
    assert code == 0, err
    sols = load_solutions(out / "study" / "solutions.toml")
    assert sols.solutions and all(s.design.graded for s in sols.solutions)
    assert (out / "figures" / "gradient.png").is_file()
    for s in sols.solutions:
        layers = s.part.segment_core_layers
        sheet = json.loads((out / "exports" / s.name / f"{s.name}-build.json").read_text())
        steps = sheet["layup"]["segments"]
        assert [st["core_layers"] for st in steps] == layers
        # the stepped part's E and zeta, simulated again, give the prediction the sheet states
        E = tuple(st["modulus_achieved_Pa"] for st in steps)
        Z = tuple(st["damping_ratio"] for st in steps)
        assert (E, Z) == s.design.segments(len(layers))
        assert swim(s.design).speed_m_s == pytest.approx(sheet["predicted"]["speed_m_s"], rel=1e-12)
        assert sheet["predicted"]["speed_m_s"] == pytest.approx(s.predicted["speed_m_s"], rel=1e-12)


def test_pipeline_with_a_taper_planform_names_and_exports_tapered_fins(in_tmp_root, run_cli):
    """`pipeline --planform taper`: one flag gives a planform study whose named fins carry their
    segments' heights, and each build sheet prints those heights and predicts the named fin's swim."""
    from fin_designer.simulate import swim
    from fin_designer.optimize.solutions import load_solutions

    out = in_tmp_root / "taper"
    code, stdout, err = run_cli("pipeline", "--out", out, "--planform", "taper", "--population", 12,
                                "--generations", 2, "--replicates", 1, "--count", 2, "--workers", 1,
                                "--min-speed", 0, "--no-step")
    assert code == 0, err
    assert "planform taper" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["study"]["planform"] == "taper"
    sols = load_solutions(out / "study" / "solutions.toml")
    assert sols.solutions and all(s.design.segment_heights_m for s in sols.solutions)
    assert any(len(set(s.design.segment_heights_m)) > 1 for s in sols.solutions)  # not all rectangles
    for s in sols.solutions:
        sheet = json.loads((out / "exports" / s.name / f"{s.name}-build.json").read_text())
        assert sheet["geometry"]["segment_heights_mm"] == pytest.approx([h * 1e3 for h in s.design.segment_heights_m], abs=0.005)  # mm, to 0.01
        assert swim(s.design).speed_m_s == pytest.approx(sheet["predicted"]["speed_m_s"], rel=1e-12)
        assert sheet["predicted"]["speed_m_s"] == pytest.approx(s.predicted["speed_m_s"], rel=1e-12)


def test_the_default_run_directory_is_one_per_printer_stiffness_and_scale(in_tmp_root):
    """Issue 30: `pipeline --printer j750` after `pipeline` met the Connex350 run's study."""
    from fin_designer.pipeline import default_run_dir

    runs = in_tmp_root / "runs"
    assert default_run_dir() == runs / "pipeline"
    assert default_run_dir("j750") == runs / "pipeline-j750"
    assert default_run_dir(stiffness="graded") == runs / "pipeline-graded"
    assert default_run_dir(paper=True) == runs / "pipeline-paper"
    assert default_run_dir("j750", "graded", True) == runs / "pipeline-j750-graded-paper"
    assert default_run_dir(planform="taper") == runs / "pipeline-taper"
    assert default_run_dir("j750", "graded", True, "taper") == runs / "pipeline-j750-graded-taper-paper"
