"""The SQLite store, re-read with plain sqlite3 (an independent reader)."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from fin_designer.robot import RobotProfile

from fin_designer.errors import StudyError
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.store import StudyStore
from fin_designer.optimize.testproblems import zdt1


def test_every_evaluation_is_stored_and_reads_back_exactly(in_tmp_root):
    info = run_study(in_tmp_root / "s", population=12, generations=3, replicates=2, seed=5, workers=1,
                     evaluate=zdt1, progress=False)
    conn = sqlite3.connect(in_tmp_root / "s" / "study.sqlite")
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    meta = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
    assert meta["settings"]["population"] == 12 and meta["settings"]["seed"] == 5
    assert meta["settings"]["evaluator"] == "fin_designer.optimize.testproblems:zdt1"
    assert meta["robot"]["max_power_W"] == pytest.approx(RobotProfile().max_power_W)
    assert set(meta["versions"]) >= {"pymoo", "numpy", "fin_designer"}
    rows = conn.execute("SELECT amplitude_rad, frequency_Hz, length_m, height_m, modulus_Pa, damping_ratio, "
                        "speed_m_s, efficiency, feasible, generation FROM individuals ORDER BY id").fetchall()
    assert len(rows) == info.n_evaluated
    a = np.array(rows, dtype=float)
    expect = zdt1(a[:, :6])
    np.testing.assert_array_equal(a[:, 6], expect["speed_m_s"])   # NaN stored as NULL -> nan
    np.testing.assert_array_equal(a[:, 7], expect["efficiency"])
    assert set(a[:, 9].astype(int)) == {0, 1, 2, 3}
    assert conn.execute("SELECT COUNT(*) FROM population").fetchone()[0] == 24
    gens = conn.execute("SELECT COUNT(*) FROM generations").fetchone()[0]
    assert gens == 2 * 4
    # Survivors point at stored individuals.
    orphans = conn.execute("SELECT COUNT(*) FROM population p LEFT JOIN individuals i ON i.id = p.individual_id "
                           "WHERE i.id IS NULL").fetchone()[0]
    assert orphans == 0
    conn.close()


def test_opening_a_missing_or_foreign_study_is_one_clear_error(in_tmp_root):
    with pytest.raises(StudyError, match="no study directory"):
        StudyStore.open(in_tmp_root / "nope")
    (in_tmp_root / "empty").mkdir()
    with pytest.raises(StudyError, match="holds no study.sqlite"):
        StudyStore.open(in_tmp_root / "empty")
    (in_tmp_root / "junk").mkdir()
    (in_tmp_root / "junk" / "study.sqlite").write_text("not a database at all " * 50)
    with pytest.raises(StudyError, match="not a readable study"):
        StudyStore.open(in_tmp_root / "junk")
