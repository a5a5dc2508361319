"""benchmarks/bench_export.py: a failing child is reported by its own error line, no traceback."""

from __future__ import annotations

import os
import sys

import pytest

from tests.conftest import load_script



@pytest.fixture(scope="module")
def bench():
    return load_script("benchmarks/bench_export.py")


def test_a_failing_child_raises_its_own_error_line(bench):
    child = [sys.executable, "-c", "import sys; print('noise', file=sys.stderr); "
             "sys.exit('fin-designer: error: no solution named Nope; known: Fin1')"]
    with pytest.raises(bench.BenchError) as info:
        bench.run_best(child, 1, dict(os.environ), "export --solution Nope")
    msg = str(info.value)
    assert msg == "`export --solution Nope` failed (exit 1): fin-designer: error: no solution named Nope; known: Fin1"
    assert bench.run_best([sys.executable, "-c", "pass"], 2, dict(os.environ))[0] > 0  # a good child is timed


def test_main_prints_one_line_and_exits_non_zero(bench, monkeypatch, capsys):
    def failing(argv, repeat, env, label=""):
        raise bench.BenchError(f"`{label}` failed (exit 1): fin-designer: error: no solution named 'Nope'")

    monkeypatch.setattr(bench, "run_best", failing)
    assert bench.main(["--repeat", "1", "--solution", "Nope"]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["bench_export: error: `python -c pass` failed (exit 1): "
                                        "fin-designer: error: no solution named 'Nope'"]
    assert "Traceback" not in err and "CalledProcessError" not in err
