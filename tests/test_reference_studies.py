"""The shipped studies are reference data; locks are taken before anything is removed and never
followed through a symbolic link; figures obey the ownership rule (issue 30, docs/robustness.md)."""

from __future__ import annotations

import fcntl
import hashlib
import os
from pathlib import Path

import pytest

EVAL = "fin_designer.optimize.testproblems:zdt1"
TINY = ["--population", "12", "--generations", "2", "--replicates", "1", "--seed", "4", "--workers", "1",
        "--evaluator", EVAL, "--no-calibration"]


def _tree(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_the_shipped_studies_carry_the_reference_marker():
    from fin_designer.ownership import is_reference, reference_study_of

    root = Path(__file__).resolve().parents[1]
    for name in ("paper", "graded", "taper"):
        assert is_reference(root / "studies" / name)
        assert reference_study_of(root / "studies" / name / "figures" / "fig7_front.png") == \
            root / "studies" / name
    assert reference_study_of(root / "studies" / "mine" / "front.csv") is None


def test_no_command_writes_into_a_reference_study_unless_forced(in_tmp_root, run_cli):
    paper = in_tmp_root / "studies" / "paper"
    before = _tree(in_tmp_root / "studies")
    code, _, err = run_cli("optimize", "--out", "studies/paper", *TINY)
    assert code == 1
    line = _one_line(err)
    assert "studies/paper is a shipped reference study" in line and "--out studies/mine" in line and "--force" in line
    assert not (paper / "study.sqlite").exists() and not (paper / "study.lock").exists()
    for argv in (("report", "studies/paper"), ("report", "studies/graded"),
                 ("compare", "studies/paper", "studies/graded", "--figure", "studies/graded/figures/compare.png"),
                 ("compare", "studies/paper", "studies/graded", "--figure", "studies/paper/figures/new.png"),
                 ("pipeline", "--out", "studies/paper/run", "--population", "8", "--generations", "1",
                  "--replicates", "1", "--no-step")):
        code, _, err = run_cli(*argv)
        assert code == 1, argv
        assert "shipped reference study" in _one_line(err) and "--force" in err, argv
    assert _tree(in_tmp_root / "studies") == before
    # a maintainer updating the reference on purpose: --force, by name
    code, _, err = run_cli("optimize", "--out", "studies/paper", *TINY, "--force")
    assert code == 0, err
    assert (paper / "study.sqlite").is_file()
    shipped = _tree(in_tmp_root / "studies")
    for argv in (("front", "studies/paper"), ("select", "studies/paper", "--no-calibration", "--count", "2"),
                 ("optimize", "--out", "studies/paper", "--resume", "--generations", "3")):
        code, _, err = run_cli(*argv)
        assert code == 1, argv
        assert "shipped reference study" in _one_line(err), argv
    assert _tree(in_tmp_root / "studies") == shipped
    code, _, err = run_cli("front", "studies/paper", "--force")
    assert code == 0, err
    assert _tree(in_tmp_root / "studies")["paper/front.csv"] != before["paper/front.csv"]


def test_a_clean_clone_front_names_a_study_of_your_own(in_tmp_root, run_cli):
    for command in ("front", "select"):
        code, _, err = run_cli(command, "studies/paper")
        assert code == 1
        line = _one_line(err)
        assert "reference study" in line and "--out studies/mine" in line
        assert "optimize --out studies/paper" not in line


def test_optimize_announces_its_scale_and_an_estimate(in_tmp_root, run_cli, monkeypatch):
    from fin_designer.optimize.runner import SWIMS_PER_S_PER_WORKER, announcement
    from fin_designer.optimize.state import StudySettings

    code, _, err = run_cli("optimize", "--out", "studies/mine", *TINY)
    assert code == 0, err
    assert "population 12 x 2 generations x 1 replicates: 36 evaluations" in err.splitlines()[0]
    # the swimming model's line: swims and a time from the stated rate
    from fin_designer.optimize.problem import ProblemSpec

    s = StudySettings(200, 500, 20, 1, "fin_designer.simulate:swim_batch", ProblemSpec())
    text = announcement(s, -1, 2, "studies/fitted")
    assert "2,004,000 swims on 2 worker(s)" in text
    minutes = 2_004_000 / (2 * SWIMS_PER_S_PER_WORKER) / 60
    assert f"about {minutes:.0f} min" in text


# -- locks ------------------------------------------------------------------------------------------

def _tiny_study(path: Path) -> Path:
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.testproblems import zdt1

    run_study(path, population=8, generations=1, replicates=1, seed=3, workers=1, evaluate=zdt1,
              progress=False, joint_margin_rad=None)
    return path / "study.sqlite"


def test_fresh_never_removes_a_study_another_process_holds(in_tmp_root, run_cli):
    db = _tiny_study(in_tmp_root / "runs" / "p" / "study")
    data = db.read_bytes()
    with open(db.parent / "study.lock", "a+") as held:  # a running optimize holds this flock
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        code, _, err = run_cli("pipeline", "--out", "runs/p", "--fresh", "--population", "8", "--generations", "1",
                               "--replicates", "1", "--no-step")
        assert code == 1
        assert "in use" in _one_line(err)
        assert db.read_bytes() == data  # refused before anything was removed
        from fin_designer.errors import StudyError
        from fin_designer.optimize.runner import run_study
        from fin_designer.optimize.testproblems import zdt1

        with pytest.raises(StudyError, match="in use"):
            run_study(db.parent, population=8, generations=1, replicates=1, seed=3, workers=1, evaluate=zdt1,
                      progress=False, fresh=True)
        assert db.read_bytes() == data
    assert not (in_tmp_root / "runs" / "p" / "calibration.toml").exists()  # the run's other outputs rolled back


@pytest.mark.parametrize("kind", ["symlink", "fifo"])
def test_a_lock_that_is_not_a_plain_file_is_refused_and_its_target_kept(in_tmp_root, run_cli, kind):
    victim = in_tmp_root / "precious.txt"
    victim.write_text("a user's file\n")
    study = in_tmp_root / "studies" / "mine"
    study.mkdir(parents=True)
    if kind == "symlink":
        (study / "study.lock").symlink_to(victim)
    else:
        os.mkfifo(study / "study.lock")
    code, _, err = run_cli("optimize", "--out", "studies/mine", *TINY)
    assert code == 1
    line = _one_line(err)
    assert "study.lock" in line and ("symbolic link" in line if kind == "symlink" else "not a regular file" in line)
    assert victim.read_text() == "a user's file\n"
    assert not (study / "study.sqlite").exists()


# -- figures ----------------------------------------------------------------------------------------

def _user_png(path: Path) -> bytes:
    """A PNG drawn by the user with matplotlib (no fin-designer tag)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    fig.savefig(path)
    plt.close(fig)
    return path.read_bytes()


def test_compare_figure_never_replaces_a_study_figure(in_tmp_root, run_cli):
    import shutil

    mine = in_tmp_root / "studies" / "copy"
    shutil.copytree(in_tmp_root / "studies" / "paper", mine)
    (mine / ".fin-designer.toml").unlink()  # a user's own copy, not a reference study
    fig7 = mine / "figures" / "fig7_front.png"
    before = fig7.read_bytes()
    code, _, err = run_cli("compare", "studies/copy", "studies/graded", "--figure", fig7)
    assert code == 1
    assert "not a comparison figure" in _one_line(err) and "--force" in err
    assert fig7.read_bytes() == before
    out = in_tmp_root / "cmp.png"
    assert run_cli("compare", "studies/copy", "studies/graded", "--figure", out)[0] == 0
    assert run_cli("compare", "studies/copy", "studies/graded", "--figure", out)[0] == 0  # its own: replaced


def test_front_never_replaces_a_users_png_of_the_same_name(in_tmp_root, run_cli):
    assert run_cli("optimize", "--out", "studies/mine", *TINY)[0] == 0
    figs = in_tmp_root / "figs"
    mine = _user_png(figs / "fig7_front.png")
    code, _, err = run_cli("front", "studies/mine", "--figures", figs)
    assert code == 1
    assert "fig7_front.png" in _one_line(err) and "--force" in err
    assert (figs / "fig7_front.png").read_bytes() == mine
    assert not (figs / "fig8_all_feasible.png").exists()  # all or nothing
    (figs / "fig7_front.png").unlink()
    assert run_cli("front", "studies/mine", "--figures", figs)[0] == 0
    assert run_cli("front", "studies/mine", "--figures", figs)[0] == 0  # its own figures: replaced


@pytest.mark.parametrize("argv", [
    ("calibrate", "data/loadcell.csv", "--out", "cal.toml", "--plot", "{dir}/calibration-fig6.png"),
    ("simulate", "--solution", "Fin2", "--plot", "{dir}/swim.png"),
    ("compare", "studies/paper", "studies/graded", "--figure", "{dir}/compare.png"),
])
def test_every_figure_writer_refuses_a_users_png_of_its_own_name(in_tmp_root, run_cli, argv):
    """A user's matplotlib plot under the tool's own file name (once taken for the tool's own, as
    figures drawn before the tag) is never replaced without --force."""
    figs = in_tmp_root / "mine"
    target = Path(argv[-1].format(dir=figs))
    mine = _user_png(target)
    code, _, err = run_cli(*(a.format(dir=figs) for a in argv))
    assert code == 1
    assert target.name in _one_line(err) and "--force" in err
    assert target.read_bytes() == mine
    assert run_cli(*(a.format(dir=figs) for a in argv), "--force")[0] == 0
    assert target.read_bytes() != mine
