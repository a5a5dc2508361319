"""Files an earlier run left behind, read safely: an earlier export's build sheet (never a blocking
read), a study store made before the margin and robust constraints (resumed as a new one is), and
one whose settings name a constraint column it lacks (one line, no pymoo traceback)."""

from __future__ import annotations

import json
import os
import re
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from test_hostile_classes import EXPORT, GRADED, _deadline, _one_line_error


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX special files")
def test_a_fifo_as_an_earlier_exports_build_sheet_never_blocks_a_re_export(in_tmp_root, run_cli):
    code, _, err = run_cli(*EXPORT)
    assert code == 0, err
    [sheet] = (in_tmp_root / "ex").glob("*/*-build.json")
    sheet.unlink()
    os.mkfifo(sheet)  # read_text() of it waited for a writer forever
    with _deadline(60):
        code, _, err = run_cli(*EXPORT)
    assert code == 0 and "Traceback" not in err, err
    assert json.loads(sheet.read_text(encoding="utf-8"))["schema"].startswith("fin-designer/build-sheet@")


def test_the_longest_file_name_is_defined_once():
    package = Path(__file__).resolve().parent.parent / "fin_designer"
    where = [p.name for p in package.rglob("*.py") if re.search(r"^NAME_MAX_BYTES\s*=", p.read_text("utf-8"), re.M)]
    assert where == ["ownership.py"]


UNIFORM = {k: v for k, v in GRADED.items() if k not in ("cores", "stiffness")}


def _alter(study: Path, margin_in_settings: bool) -> None:
    """A store without the g_margin and g_robust columns: as made before those constraints (its
    settings name neither), or contradicting its settings (they name the margin)."""
    conn = sqlite3.connect(study / "study.sqlite")
    with conn:
        for column in ("g_margin", "g_robust"):
            conn.execute(f"ALTER TABLE individuals DROP COLUMN {column}")
        settings = json.loads(conn.execute("SELECT value FROM meta WHERE key = 'settings'").fetchone()[0])
        if margin_in_settings:
            settings["problem"]["max_joint_angle_rad"] = 0.45
        else:
            settings["problem"].pop("max_joint_angle_rad", None)
        conn.execute("UPDATE meta SET value = ? WHERE key = 'settings'", (json.dumps(settings),))
    conn.close()


@pytest.mark.parametrize("kind", [GRADED, UNIFORM], ids=["graded", "uniform"])
def test_a_store_made_before_the_margin_and_robust_constraints_resumes_as_a_new_one(in_tmp_root, kind):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import StudyStore

    for name in ("old", "new"):
        run_study(in_tmp_root / name, **{**kind, "joint_margin_rad": None})
    _alter(in_tmp_root / "old", margin_in_settings=False)
    stored = {}
    for name in ("old", "new"):
        run_study(in_tmp_root / name, resume=True, generations=3, workers=1, evaluate=kind["evaluate"], progress=False)
        store = StudyStore.open(in_tmp_root / name)
        try:
            stored[name] = store.individuals()
        finally:
            store.close()
    assert stored["old"]["generation"].max() == 3
    for key in ("generation", "modulus_Pa", "f1", "f2", "cv", "feasible"):
        np.testing.assert_array_equal(stored["old"][key], stored["new"][key])


@pytest.mark.parametrize("kind", [GRADED, UNIFORM], ids=["graded", "uniform"])
def test_a_store_lacking_a_constraint_column_its_settings_name_is_refused_in_one_line(in_tmp_root, run_cli, kind):
    from fin_designer.optimize.runner import run_study

    run_study(in_tmp_root / "g", **kind)
    _alter(in_tmp_root / "g", margin_in_settings=True)
    code, _, err = run_cli("optimize", "--out", "g", "--resume", "--generations", "2", "--workers", "1")
    _one_line_error(code, err, r"settings name constraint column\(s\) g_margin, which its individuals table lacks")
